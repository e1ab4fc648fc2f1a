"""A Gymnasium environment over the contour-following task (dissertation Table 4.1)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from activetouch.actions import Move
from activetouch.beliefs import AgentState
from activetouch.envs.actions import DECIDE, MoveSet
from activetouch.envs.adapter import ContourTaskView
from activetouch.envs.render import belief_image
from activetouch.tasks.contour import ContourTask


class ContourEnv(gym.Env):
    """Follow a disk's edge by tapping: the correction steps of Table 4.1 as actions.

    An episode is the task's: an initial correction sequence and
    ``iterations`` prediction/correction iterations. In a correction sequence
    each action either moves along the normal of the prediction direction
    by whole cells of the radial "where" axis and taps
    (:class:`~activetouch.envs.MoveSet`, relative moves), or decides
    (action ``0``): the sequence ends, its estimate is scored, and the
    sensor makes the passive prediction step of ``step`` mm along the
    estimated tangent turned by ``offset`` degrees, taps and starts a fresh
    belief. A sequence that reaches ``max_corrections`` taps ends on any
    action. The observation is the agent state over (radial position mm,
    tangent angle degrees) with the taps of this sequence and the iteration.

    The reward is eq. 4.1 term by term: ``-a`` per step (the tap acted
    on), ``-b |move|`` per correction move (mm), and ``-g |estimated radial
    position - focal point|`` when a sequence after the first ends, so an
    episode's return is ``-(a N_taps + b L_active + g E_track)``; the final
    ``info["episode_return"]`` computes it as the task does. Driven by the
    task's rule with ``theta = (threshold, offset)`` and the same seed, the
    episode is ``task.episode(theta, numpy.random.default_rng(seed))``.

    Parameters
    ----------
    task : ContourTask or ContourTaskView
        The task.
    offset : float
        Turn of the prediction step towards the disk, degrees.
    reach : int, optional
        Largest correction move, cells; the number of radial cells by default.
    render_mode : {"rgb_array"}, optional
        :meth:`render` draws the current sequence's belief.

    Examples
    --------
    >>> env = ContourEnv(ContourTask(iterations=2))
    >>> obs, info = env.reset(seed=0)
    >>> sorted(obs), int(obs["iteration"])
    (['estimate', 'iteration', 'probability', 'taps'], 0)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012 - gymnasium declares it an instance attribute

    def __init__(
        self,
        task: ContourTask | ContourTaskView,
        offset: float = 0.0,
        reach: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.view = task if isinstance(task, ContourTaskView) else ContourTaskView.of(task)
        if not np.isfinite(offset):
            raise ValueError(f"offset must be a finite number of degrees, got {offset}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.offset, self.render_mode = float(offset), render_mode
        view = self.view
        self.moves = MoveSet(view.where.spacing, reach or len(view.where))
        self.action_space = spaces.Discrete(self.moves.n)
        where = view.where.values
        self.observation_space = spaces.Dict(
            {
                "estimate": spaces.Box(
                    np.array([where.min(), 0.0]), np.array([where.max(), 360.0]), dtype=np.float64
                ),
                "probability": spaces.Box(0.0, 1.0, (2,), dtype=np.float64),
                "taps": spaces.Discrete(view.max_corrections + 1),
                "iteration": spaces.Discrete(view.iterations + 1),
            }
        )
        self._state: AgentState | None = None
        self._done = True

    @property
    def agent_state(self) -> AgentState:
        """The agent state after the last tap."""
        if self._state is None:
            raise RuntimeError("reset the environment first")
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode: a random start near the edge (from ``self.np_random``), one tap."""
        super().reset(seed=seed)
        self._filter = self.view.estimator()
        self._iteration, self._taps, self._active, self._track = 0, 0, 0.0, 0.0
        self._normal = -np.pi / 2
        self._done = False
        self._start_sequence(self.view.world.reset(self.np_random))
        return self._observation(), self._info()

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Correct (move and tap) or decide (end the sequence, predict, tap)."""
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        view, s = self.view, self.agent_state
        a, b, g = view.weights
        reward = -a
        if int(action) == DECIDE or s.step >= view.max_corrections:
            if self._iteration > 0:
                error = abs(s.estimate["position"] - view.focal_point)
                self._track += error
                reward -= g * error
            self._iteration += 1
            if self._iteration > view.iterations:
                self._done = True
                info = self._info()
                info["episode_return"] = -(a * self._taps + b * self._active + g * self._track)
                return self._observation(), reward, True, False, info
            direction = np.radians(s.estimate["angle"] + self.offset)
            self._normal = direction - np.pi / 2
            tap = view.world.act(
                Move({"x": view.step * np.cos(direction), "y": view.step * np.sin(direction)})
            )
            self._start_sequence(tap)
            return self._observation(), reward, False, False, self._info()
        if self._iteration == 0:
            self._normal = np.radians(s.estimate["angle"]) - np.pi / 2
        delta = self.moves.delta(int(action), s.estimate["position"])
        self._active += abs(delta)
        self._filter.predict(Move({"position": delta}))
        tap = view.world.act(
            Move({"x": delta * np.cos(self._normal), "y": delta * np.sin(self._normal)})
        )
        self._absorb(tap)
        return self._observation(), reward - b * abs(delta), False, False, self._info()

    def _start_sequence(self, tap: Any) -> None:
        self._filter.reset(self.np_random)  # a grid filter draws nothing from it
        self._absorb(tap)

    def _absorb(self, tap: Any) -> None:
        self._filter.update(tap)
        self._taps += 1
        self._state = self._filter.summary()

    def _observation(self) -> dict[str, Any]:
        s, space = self.agent_state, self.observation_space
        assert isinstance(space, spaces.Dict)
        box = space["estimate"]
        assert isinstance(box, spaces.Box)
        return {
            "estimate": np.clip([s.estimate["position"], s.estimate["angle"]], box.low, box.high),
            "probability": np.clip([s.probability["position"], s.probability["angle"]], 0, 1),
            "taps": int(s.step),
            "iteration": min(self._iteration, self.view.iterations),
        }

    def _info(self) -> dict[str, Any]:
        return {
            "taps": self._taps,
            "position": self.view.world.position,
            "true_state": dict(self.view.world.true_state),
        }

    def render(self) -> np.ndarray | None:
        """The current sequence's belief as an RGB array (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        if self._state is None:
            raise RuntimeError("reset the environment before rendering")
        return belief_image(
            self._filter.belief,
            self._state,
            self.view.world.true_state,
            "position",
            "angle",
            what_label="angle (deg)",
        )
