"""The task contract: what learning, brute force, plots, the CLI and executors rely on.

A task is a policy search problem: a box of policy parameters, an episode
for one parameter vector, and the episode's return. Everything above the
task layer (:func:`activetouch.search.optimise`, ``learn``, brute force,
the CLI) takes any :class:`Task`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.tasks.theta import check_thetas


class Task(ABC):
    """A goal for a tactile agent: episodes of a parameterised policy and their returns.

    Subclass this and implement :meth:`episode`, :meth:`episode_return` and
    :meth:`config`, and set :attr:`param_names`, :attr:`param_units` and
    :attr:`param_bounds`. The defaults run every episode through
    :meth:`episode`; a task with a faster engine overrides :meth:`batch`
    and :meth:`returns`, which must give the same numbers (in distribution
    where the draws differ) and says so in :attr:`vectorised`.

    Attributes
    ----------
    param_names : tuple of str
        Names of the policy parameters, in ``theta`` order.
    param_units : tuple of str
        Their units ("probability", "mm", "deg").
    param_bounds : (ndarray, ndarray)
        The box the search explores, each of shape (d,).

    Examples
    --------
    >>> from activetouch.tasks.perception import CurvatureTask
    >>> task = CurvatureTask(c=0.1)
    >>> isinstance(task, Task), task.param_names, task.param_units
    (True, ('threshold', 'focal_point'), ('probability', 'mm'))
    >>> task.batch([[0.5, -20.0]], [[np.random.default_rng(0)] * 2]).shape
    (1, 2)
    """

    param_names: tuple[str, ...]
    param_units: tuple[str, ...]
    param_bounds: tuple[np.ndarray, np.ndarray]

    @abstractmethod
    def episode(self, theta: ArrayLike, rng: np.random.Generator) -> Any:
        """Run one episode of the policy ``theta`` (shape (d,)); ``rng`` is its only randomness."""

    @abstractmethod
    def episode_return(self, episode: Any) -> float:
        """The return of an episode :meth:`episode` produced (to maximise)."""

    @abstractmethod
    def config(self) -> dict:
        """The task's identity as a JSON-able dict: equal dicts mean the same task."""

    @property
    def vectorised(self) -> bool:
        """Whether :meth:`batch` and :meth:`returns` run a fast engine instead of the loop."""
        return False

    def check_thetas(self, thetas: ArrayLike) -> np.ndarray:
        """Return ``thetas`` as an (n, d) array inside the bounds, or raise ``ValueError``."""
        return check_thetas(thetas, self.param_bounds, self.param_names)

    def returns(self, thetas: ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """Return of one episode per row of ``thetas`` (n, d), all drawn from ``rng``."""
        t = self.check_thetas(thetas)
        return np.array([self.episode_return(self.episode(row, rng)) for row in t])

    def batch(self, thetas: ArrayLike, rngs: list[list[np.random.Generator]]) -> np.ndarray:
        """Returns of ``samples`` episodes per candidate, shape (n, samples).

        ``rngs[i][s]`` drives episode ``s`` of candidate ``i``, so the numbers
        do not depend on how candidates are grouped or which process runs
        them (the search layer's batched objective).
        """
        t = self.check_thetas(thetas)
        samples = samples_per_candidate(rngs, len(t))
        out = [
            [self.episode_return(self.episode(row, g)) for g in gens]
            for row, gens in zip(t, rngs, strict=True)
        ]
        return np.array(out, dtype=float).reshape(len(t), samples)

    def evaluate(self, thetas: ArrayLike, rng: np.random.Generator, samples: int = 1) -> np.ndarray:
        """Returns of ``samples`` episodes per row of ``thetas``, shape (n, samples).

        Each episode gets its own generator spawned from ``rng``.
        """
        t = self.check_thetas(thetas)
        if int(samples) < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        gens = rng.spawn(len(t) * int(samples))
        rows = [gens[i * samples : (i + 1) * samples] for i in range(len(t))]
        return self.batch(t, rows)

    def objective(self, theta: ArrayLike, rng: np.random.Generator) -> float:
        """The return of one episode with policy ``theta`` (shape (d,)), to maximise."""
        return float(self.batch(np.asarray(theta, dtype=float)[None, :], [[rng]])[0, 0])

    def __call__(self, theta: ArrayLike, rng: np.random.Generator) -> float:
        # a task is an objective for activetouch.search
        return self.objective(theta, rng)


def samples_per_candidate(rngs: list[list[np.random.Generator]], n: int) -> int:
    """Episodes per candidate of a :meth:`Task.batch` call's generators, or ``ValueError``.

    ``rngs`` must hold one list per candidate (``n``), all equally long.

    >>> samples_per_candidate([[np.random.default_rng(0)]] * 3, 3)
    1
    """
    if len(rngs) != n or len({len(r) for r in rngs}) > 1:
        raise ValueError(f"need one equally long generator list per candidate ({n})")
    return len(rngs[0]) if rngs else 0
