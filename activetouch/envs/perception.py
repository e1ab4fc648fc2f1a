"""A Gymnasium environment over a perception task (curvature, orientation, the real edge)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.beliefs import AgentState
from activetouch.envs.actions import DECIDE, MoveSet
from activetouch.envs.adapter import EstimatorFactory, FocalTask, FocalTaskView
from activetouch.envs.render import belief_image
from activetouch.estimators import StateEstimator
from activetouch.tasks.reward import bayes_risk_return

OBSERVATIONS = ("state", "features")
"""What an environment can observe: the agent state, or the raw tap features."""


def state_space(view: FocalTaskView) -> spaces.Dict:
    """The observation space of the agent state of a perception task.

    ``estimate`` and ``probability`` are ``(where, what)`` pairs: the MAP
    estimates (mm, class value or degrees) and their marginal posterior
    probabilities; ``taps`` counts the taps so far.
    """
    lo_w = min(view.where_range[0], float(view.where.values.min()))
    hi_w = max(view.where_range[1], float(view.where.values.max()))
    if view.what_period is None:
        lo_k, hi_k = float(view.what.values.min()), float(view.what.values.max())
    else:
        lo_k, hi_k = 0.0, float(view.what_period)
    return spaces.Dict(
        {
            "estimate": spaces.Box(
                np.array([lo_w, lo_k]), np.array([hi_w, hi_k]), dtype=np.float64
            ),
            "probability": spaces.Box(0.0, 1.0, (2,), dtype=np.float64),
            "taps": spaces.Discrete(view.max_steps + 1),
        }
    )


def state_observation(state: AgentState, where: str, what: str, space: spaces.Dict) -> dict:
    """An agent state as an observation of :func:`state_space` (clipped into the box)."""
    box = space["estimate"]
    assert isinstance(box, spaces.Box)
    estimate = np.clip([state.estimate[where], state.estimate[what]], box.low, box.high)
    probability = np.clip([state.probability[where], state.probability[what]], 0.0, 1.0)
    return {"estimate": estimate, "probability": probability, "taps": int(state.step)}


class PerceptionEnv(gym.Env):
    """Identify the "what" variable of a perception task by tapping, as a Gymnasium env.

    Each episode is one episode of the task: :meth:`reset` draws the hidden
    state and makes the first tap; each :meth:`step` either decides (action
    ``0``: report the estimator's MAP "what") or moves along the task's
    "where" axis and taps again (see :class:`~activetouch.envs.MoveSet`).
    After ``max_steps`` taps every action decides (the task's forced
    decision). The observation is the agent state ``<x_MAP, P(x_MAP)>`` as
    a ``Dict`` space (:func:`state_space`) or, with
    ``observation="features"``, the tap's raw features (a ``Box``).

    The reward is the task's negative Bayes risk, term by term: ``-c`` at
    every step (the tap the agent acts on) and ``-1`` more for a wrong
    decision (wrong by the task's own rule, :attr:`FocalTaskView.correct`),
    so an episode's return is ``-(c T + e)``, the task's return
    for the same taps and decision; the final ``info["episode_return"]``
    is that return computed as the task computes it. With the same seed and
    the task's :class:`~activetouch.policies.ActiveFocal` decisions,
    episodes equal ``task.episode(theta, numpy.random.default_rng(seed))``.

    Parameters
    ----------
    task : FocalTask or FocalTaskView
        The task (its world, estimator, cost, step limit, decision rule):
        a :class:`~activetouch.tasks.perception.FocalPerceptionTask` or an
        :class:`~activetouch.tasks.edge.EdgeTask`.
    observation : {"state", "features"}
        What the agent observes.
    targets : array_like of float, optional
        Move to these positions (mm) instead of by relative cells
        (:class:`~activetouch.envs.MoveSet`).
    reach : int, optional
        Largest relative move, cells; the number of "where" cells by default.
    estimator : callable, optional
        ``f(task) -> StateEstimator``: the agent's estimator instead of the task's.
    render_mode : {"rgb_array"}, optional
        :meth:`render` returns the belief drawn as an RGB array.

    Examples
    --------
    >>> from activetouch.tasks.perception import CurvatureTask
    >>> env = PerceptionEnv(CurvatureTask(c=0.1))
    >>> obs, info = env.reset(seed=0)
    >>> obs["taps"], env.action_space
    (1, Discrete(202))
    >>> obs, reward, terminated, truncated, info = env.step(0)
    >>> terminated, reward == info["episode_return"]
    (True, True)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012 - gymnasium declares it an instance attribute

    def __init__(
        self,
        task: FocalTask | FocalTaskView,
        observation: str = "state",
        targets: ArrayLike | None = None,
        reach: int | None = None,
        estimator: EstimatorFactory | None = None,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(task, FocalTaskView):
            if estimator is not None:
                raise ValueError("give the estimator to FocalTaskView.of, not with a view")
            self.view = task
        else:
            self.view = FocalTaskView.of(task, estimator)
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.observation = observation
        view = self.view
        self.moves = MoveSet(view.where.spacing, reach or len(view.where), targets)
        self.action_space = spaces.Discrete(self.moves.n)
        self._state_space = state_space(view)
        if observation == "state":
            self.observation_space = self._state_space
        else:
            self.observation_space = spaces.Box(-np.inf, np.inf, view.feature_shape, np.float64)
        self._estimator: StateEstimator | None = None
        self._state: AgentState | None = None
        self._truth: dict[str, float] = {}
        self._done = True

    @property
    def agent_state(self) -> AgentState:
        """The agent state after the last tap."""
        if self._state is None:
            raise RuntimeError("reset the environment first")
        return self._state

    @property
    def estimator(self) -> StateEstimator:
        """This episode's state estimator."""
        if self._estimator is None:
            raise RuntimeError("reset the environment first")
        return self._estimator

    def action_of(self, action: Move | Any) -> int:
        """The action index of a decision maker's Move or Decision (relative moves only)."""
        return self.moves.action_of(action, self.view.where.name)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode: draw the hidden state (from ``self.np_random``) and tap once."""
        super().reset(seed=seed)
        rng = self.np_random
        # the order of run_episode: the estimator, then the world, share one generator
        self._estimator = estimator = self.view.estimator()
        estimator.reset(rng)
        tap = self.view.world.reset(rng)
        self._done = False
        return self._absorb(tap), self._info()

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Decide (``0``) or move and tap again; see the class docstring for the reward."""
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        view, state = self.view, self.agent_state
        where, what = view.where.name, view.what.name
        if int(action) == DECIDE or state.step >= view.max_steps:
            decision = state.estimate[what]
            correct = view.correct(decision, self._truth)
            self._done = True
            info = self._info()
            info.update(
                decision=decision,
                correct=correct,
                forced=int(action) != DECIDE,
                episode_return=float(bayes_risk_return(state.step, correct, view.c)),
            )
            return self._observation(), -view.c - (0.0 if correct else 1.0), True, False, info
        move = Move({where: self.moves.delta(int(action), state.estimate[where])})
        tap = view.world.act(move)
        self.estimator.predict(move)
        return self._absorb(tap), -view.c, False, False, self._info()

    def _absorb(self, tap: Any) -> Any:
        self.estimator.update(tap)
        self._state = self.estimator.summary()
        self._truth = dict(self.view.world.true_state)
        self._tap = np.array(tap, dtype=float)
        return self._observation()

    def _observation(self) -> Any:
        if self.observation == "features":
            return self._tap.copy()
        return state_observation(
            self.agent_state, self.view.where.name, self.view.what.name, self._state_space
        )

    def _info(self) -> dict[str, Any]:
        return {"taps": int(self.agent_state.step), "true_state": dict(self._truth)}

    def render(self) -> np.ndarray | None:
        """The belief and the agent state as an RGB array (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        if self._state is None:
            raise RuntimeError("reset the environment before rendering")
        view = self.view
        unit = "class index" if view.what_period is None else "deg"
        return belief_image(
            self.estimator.belief,
            self._state,
            self._truth,
            view.where.name,
            view.what.name,
            what_label=f"{view.what.name} ({unit})",
        )
