"""Many perception episodes in lockstep: a batched Gymnasium ``VectorEnv`` over a replay."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from activetouch.envs.actions import DECIDE, MoveSet
from activetouch.envs.adapter import FocalTaskView
from activetouch.envs.perception import OBSERVATIONS, state_space
from activetouch.tasks.perception import FocalPerceptionTask
from activetouch.tasks.replay import ReplayWorld

try:  # gymnasium >= 1.1 names the autoreset modes
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP: Any = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - gymnasium 1.0
    _NEXT_STEP = "NextStep"


class PerceptionVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` :class:`~activetouch.envs.PerceptionEnv` episodes as array operations.

    The histogram filter of the task on its replayed test taps, written over
    a batch of episodes (log-probabilities of shape ``(num_envs, where,
    what)``, the precomputed likelihood table, the replay's vectorised tap
    look-up), so a step of 1000 episodes costs about as much as a few single
    steps. Sub-environment ``i`` draws from its own generator exactly as a
    :class:`~activetouch.envs.PerceptionEnv` seeded alike would, so the
    observations, rewards and terminations equal those of a
    ``gymnasium.vector.SyncVectorEnv`` of single environments with the same
    seeds (``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i``).
    Finished episodes reset on the next step (Gymnasium's ``NEXT_STEP``
    autoreset: that step's action is ignored, its reward is 0). The infos
    hold ``taps`` for every episode and, where one ended, ``episode_return``
    and ``correct`` (with Gymnasium's ``_key`` masks).

    Parameters
    ----------
    task : FocalPerceptionTask or FocalTaskView
        A task whose estimator is its histogram filter on a replay world
        (``task.vectorised``).
    num_envs : int
        Episodes run at once.
    observation, targets, reach
        As for :class:`~activetouch.envs.PerceptionEnv`.

    Examples
    --------
    >>> from activetouch.tasks.perception import CurvatureTask
    >>> envs = PerceptionVectorEnv(CurvatureTask(c=0.1), num_envs=3)
    >>> obs, info = envs.reset(seed=0)
    >>> obs["probability"].shape, envs.action_space
    ((3, 2), MultiDiscrete([202 202 202]))
    """

    metadata = {"autoreset_mode": _NEXT_STEP}  # noqa: RUF012 - gymnasium declares it an instance attribute

    def __init__(
        self,
        task: FocalPerceptionTask | FocalTaskView,
        num_envs: int,
        observation: str = "state",
        targets: ArrayLike | None = None,
        reach: int | None = None,
    ) -> None:
        view = task if isinstance(task, FocalTaskView) else FocalTaskView.of(task)
        if view.table is None or view.replay is None:
            raise ValueError(
                "the vectorised environment needs the task's histogram filter on replayed "
                "taps (task.vectorised); use gymnasium.vector.SyncVectorEnv of PerceptionEnv"
            )
        self._replay: ReplayWorld = view.replay
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        self.view, self.num_envs, self.observation = view, int(num_envs), observation
        self.moves = MoveSet(view.where.spacing, reach or len(view.where), targets)
        self.single_action_space = spaces.Discrete(self.moves.n)
        self._state_space = state_space(view)
        if observation == "state":
            self.single_observation_space = self._state_space
        else:
            self.single_observation_space = spaces.Box(
                -np.inf, np.inf, view.feature_shape, np.float64
            )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._shape = (len(view.where), len(view.what))
        self._table = np.asarray(view.table, dtype=float).reshape(-1, *self._shape)
        n = self.num_envs
        self._rngs: list[np.random.Generator] = []
        self._log = np.zeros((n, *self._shape))
        self._k = np.zeros(n, dtype=np.intp)
        self._x = np.zeros(n)
        self._taps = np.zeros(n, dtype=np.int64)
        self._tap = np.zeros(n, dtype=np.intp)
        self._finished = np.zeros(n, dtype=bool)
        self._estimate = np.zeros((n, 2))
        self._probability = np.zeros((n, 2))
        self._best = np.zeros(n, dtype=np.intp)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start every episode; ``seed`` is one int (``s + i`` per episode) or one per episode."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
        self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self._start(np.arange(self.num_envs))
        self._finished[:] = False
        return self._observation(), self._info()

    def step(
        self, actions: ArrayLike
    ) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of every episode (episodes that ended last step reset instead)."""
        if not self._rngs:
            raise RuntimeError("reset the environment first")
        a = np.asarray(actions, dtype=np.intp).reshape(-1)
        if a.shape != (self.num_envs,) or a.min() < 0 or a.max() >= self.moves.n:
            raise ValueError(f"actions must be {self.num_envs} ints in 0..{self.moves.n - 1}")
        c, max_steps = self.view.c, self.view.max_steps
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        restart = np.flatnonzero(self._finished)
        live = ~self._finished
        decide = live & ((a == DECIDE) | (self._taps >= max_steps))
        move = np.flatnonzero(live & ~decide)
        correct = self.view.what.values[self._best] == self._replay.classes[self._k]
        rewards[live] = -c
        rewards[decide & ~correct] -= 1.0
        terminated[decide] = True
        episode_return = np.where(correct, 0.0, -1.0) - c * self._taps
        if move.size:
            cells = self.moves.cells(a[move], self._estimate[move, 0])
            delta = self.moves.spacing * cells
            self._x[move] = self._replay.clip(self._x[move] + delta)
            self._shift(move, cells)
            self._tap_and_update(move)
        if restart.size:
            self._start(restart)
        self._finished = decide
        info = self._info()
        info["episode_return"] = np.where(decide, episode_return, 0.0)
        info["_episode_return"] = decide.copy()
        info["correct"] = decide & correct
        info["_correct"] = decide.copy()
        return self._observation(), rewards, terminated, np.zeros_like(terminated), info

    # -- the batched histogram filter -------------------------------------------------
    def _start(self, idx: np.ndarray) -> None:
        replay = self._replay
        for i in idx:
            rng = self._rngs[i]
            self._k[i] = rng.integers(replay.classes.size)
            self._x[i] = replay.positions[rng.integers(replay.positions.size)]
        self._log[idx] = -np.log(self._log[0].size)  # GridBelief's uniform prior
        self._taps[idx] = 0
        self._tap_and_update(idx)

    def _tap_and_update(self, idx: np.ndarray) -> None:
        u = np.array([self._rngs[i].random() for i in idx])
        tap = self._replay.lookup(self._k[idx], self._x[idx], u)
        self._tap[idx] = tap
        self._log[idx] = self._normalised(self._log[idx] + self._table[tap])
        self._taps[idx] += 1
        self._summarise(idx)

    def _shift(self, idx: np.ndarray, cells: np.ndarray) -> None:
        """GridBelief.shift along "where" for each episode by its own number of cells."""
        moved = cells != 0
        idx, cells = idx[moved], cells[moved]
        if not idx.size:
            return
        n_where = self._shape[0]
        fill = -np.log(self._log[0].size)
        shift = np.clip(cells, -n_where, n_where)
        padded = np.pad(self._log[idx], ((0, 0), (n_where, n_where), (0, 0)), constant_values=fill)
        windows = np.lib.stride_tricks.sliding_window_view(padded, n_where, axis=1)
        out = windows[np.arange(idx.size), n_where - shift].transpose(0, 2, 1)
        self._log[idx] = self._normalised(out)

    @staticmethod
    def _normalised(log: np.ndarray) -> np.ndarray:
        flat = log.reshape(log.shape[0], -1)
        m = flat.max(axis=1, keepdims=True)
        z = m + np.log(np.sum(np.exp(flat - m), axis=1, keepdims=True))
        return (flat - z).reshape(log.shape)

    def _summarise(self, idx: np.ndarray) -> None:
        """Per-axis marginal MAP and its probability, as GridBelief.summary computes them."""
        log = self._log[idx]
        p = np.exp(log - log.reshape(idx.size, -1).max(axis=1)[:, None, None])
        rows = np.arange(idx.size)
        for j, (axis, other) in enumerate(((self.view.where, 2), (self.view.what, 1))):
            m = p.sum(axis=other)
            m /= m.sum(axis=1, keepdims=True)
            best = np.argmax(m, axis=1)
            self._estimate[idx, j] = axis.values[best]
            self._probability[idx, j] = m[rows, best]
            if j == 1:
                self._best[idx] = best

    def _observation(self) -> Any:
        if self.observation == "features":
            return self._replay.features[self._tap].copy()
        box = self._state_space["estimate"]
        assert isinstance(box, spaces.Box)
        return {
            "estimate": np.clip(self._estimate, box.low, box.high),
            "probability": np.clip(self._probability, 0.0, 1.0),
            "taps": self._taps.copy(),
        }

    def _info(self) -> dict[str, Any]:
        return {"taps": self._taps.copy(), "_taps": np.ones(self.num_envs, dtype=bool)}
