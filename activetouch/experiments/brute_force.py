"""The brute-force objective surface and an unbiased estimate of its optimum (section 4.1.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from activetouch.errors import ConfigurationError
from activetouch.tasks.task import Task

#: Most episodes of one surface (grid cells x samples): their draws take about 1 GiB.
MAX_SURFACE_EPISODES = 2_000_000


@dataclass(frozen=True)
class BruteForce:
    """A gridded objective surface and its best policy.

    Attributes
    ----------
    grid : (ndarray, ndarray)
        The two parameter axes, shapes (T,) and (F,).
    mean, std : ndarray, shape (T, F)
        Mean and standard deviation of single-episode returns per grid point.
    samples : int
        Episodes per grid point.
    theta : ndarray, shape (2,)
        The best policy after re-evaluation.
    value, value_se : float
        Its expected return, estimated from a third, independent set of
        episodes, and the standard error of that estimate.
    """

    grid: tuple[np.ndarray, np.ndarray]
    mean: np.ndarray
    std: np.ndarray
    samples: int
    theta: np.ndarray
    value: float
    value_se: float

    def within(self, returns: ArrayLike, fraction: float = 0.05) -> np.ndarray:
        """Whether each expected return is within ``fraction`` of the optimum's.

        The criterion of section 4.1.5 as issue 5 states it: a return ``r``
        is within 5% when ``value - r <= 0.05 |value|`` (returns are
        negative Bayes risks, so "within" means at most 5% worse).

        Parameters
        ----------
        returns : array_like, shape (n,)
            Expected returns of learned policies (fresh episodes).
        fraction : float
            Allowed shortfall as a fraction of ``|value|``, > 0.

        Returns
        -------
        ndarray of bool, shape (n,)

        Examples
        --------
        >>> g = (np.zeros(1), np.zeros(1))
        >>> bf = BruteForce(g, np.zeros((1, 1)), np.zeros((1, 1)), 1, np.zeros(2), -0.2, 0.0)
        >>> bf.within([-0.205, -0.215, -0.1]).tolist()
        [True, False, True]
        """
        if not (np.isfinite(fraction) and fraction > 0):
            raise ValueError(f"fraction must be a positive number, got {fraction!r}")
        r = np.asarray(returns, dtype=float)
        if np.isnan(r).any():
            raise ValueError("returns contain NaN")
        return self.value - r <= fraction * abs(self.value)

    def to_dict(self) -> dict:
        """Plain-JSON form (for ``summary.json`` and plotting data)."""
        return {
            "grid": [g.tolist() for g in self.grid],
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "samples": self.samples,
            "theta": self.theta.tolist(),
            "value": self.value,
            "value_se": self.value_se,
        }


def grid_returns(task, thetas: np.ndarray, samples: int, rng: np.random.Generator) -> np.ndarray:
    """Returns of ``samples`` episodes for each row of ``thetas``, shape (n, samples).

    A :class:`~activetouch.tasks.task.Task` runs them through ``returns``
    (vectorised where it has a fast path); any other objective one call each.
    """
    if isinstance(task, Task):
        flat = task.returns(np.repeat(thetas, samples, axis=0), rng)
        return np.asarray(flat).reshape(len(thetas), samples)
    return np.array([[task.objective(t, rng) for _ in range(samples)] for t in thetas])


def brute_force_optimum(
    task,
    grid: tuple[ArrayLike, ArrayLike],
    samples: int,
    rng: np.random.Generator,
    refine: int = 8,
    refine_samples: int | None = None,
) -> BruteForce:
    """Evaluate the objective on a grid, then re-evaluate the best cells with fresh episodes.

    The maximum of a noisy grid is biased upwards (the best of many noisy
    means is partly luck). The ``refine`` best cells are therefore
    evaluated again on independent episodes, the best of those is chosen,
    and its value is estimated once more on episodes used for nothing else:
    the "brute-force optimum" that learned policies are compared with.

    Parameters
    ----------
    task : object
        Anything with ``objective(theta, rng)`` (and, faster, ``returns``).
    grid : (array_like, array_like)
        Values of the two policy parameters.
    samples : int
        Episodes per grid point.
    rng : numpy.random.Generator
        Source of all episodes.
    refine : int
        Number of best cells re-evaluated.
    refine_samples : int, optional
        Episodes per re-evaluated cell (default ``10 * samples``).
    """
    a, b = (np.asarray(g, dtype=float) for g in grid)
    if a.ndim != 1 or b.ndim != 1 or a.size == 0 or b.size == 0:
        raise ValueError("the grid needs two non-empty 1-D axes")
    if samples < 1 or refine < 1:
        raise ValueError("samples and refine must be >= 1")
    if a.size * b.size * samples > MAX_SURFACE_EPISODES:
        raise ConfigurationError(
            f"a {a.size} x {b.size} grid of {samples} episodes each is "
            f"{a.size * b.size * samples:,} episodes; at most {MAX_SURFACE_EPISODES:,} at once"
        )
    cells = np.stack(np.meshgrid(a, b, indexing="ij"), axis=-1).reshape(-1, 2)
    r = grid_returns(task, cells, samples, rng)
    mean = r.mean(axis=1).reshape(a.size, b.size)
    std = r.std(axis=1).reshape(a.size, b.size)
    top = np.argsort(mean.ravel())[::-1][: min(refine, cells.shape[0])]
    n = refine_samples or 10 * samples
    fresh = grid_returns(task, cells[top], n, rng)
    theta = cells[top[int(np.argmax(fresh.mean(axis=1)))]].copy()
    value = grid_returns(task, theta[None, :], n, rng)[0]
    return BruteForce(
        (a, b), mean, std, samples, theta, float(value.mean()), float(value.std() / np.sqrt(n))
    )
