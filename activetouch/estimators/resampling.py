"""Particle resampling: filterpy's resamplers, vectorised, driven by a numpy Generator.

The schemes are those of ``filterpy.monte_carlo`` and return the same
indices from the same uniform numbers (a test checks this against filterpy
itself), with two differences:

- the uniform numbers come from the given ``numpy.random.Generator``, not
  from numpy's global random state, which would make results depend on
  everything else that touches it and is not thread safe;
- filterpy's systematic and stratified resamplers walk the cumulative sum
  in a Python loop (``2 n`` iterations, about 10 ms for 20,000 particles);
  here that walk is one ``np.searchsorted``, which finds the same index for
  every position: the first ``j`` with ``position < cumsum[j]``.

:func:`filterpy_resample` runs filterpy's own code on the Generator's
numbers, the reference the tests and ``benchmarks/particle.py`` compare with.
"""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

METHODS = ("systematic", "stratified", "multinomial")
"""The resampling schemes of ``filterpy.monte_carlo`` that :func:`resample` offers.

filterpy's ``residual_resample`` is left out: in filterpy 2.0.0 it takes the
residual as ``w - floor(n w)`` instead of ``n w - floor(n w)``, which goes
negative for any particle with a copy (rlabbe/filterpy#290, open).
"""


def _checked(weights: ArrayLike, method: str) -> tuple[np.ndarray, np.ndarray]:
    """Normalised weights whose cumulative sum ends above 1 (see below), and that sum."""
    if method not in METHODS:
        raise ValueError(f"unknown resampling method {method!r}; expected one of {METHODS}")
    w = np.array(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError("weights must be finite and >= 0")
    total = w.sum()
    if total <= 0:
        raise ValueError("weights are all zero; there is nothing to resample from")
    w /= total
    # The systematic and stratified schemes find, for each position in [0, 1), the
    # first cumulative sum above it; if round-off leaves the sum's last entry at or
    # below the largest position there is none (filterpy's loop raises IndexError).
    # Topping up the last positive weight until the sum exceeds 1 costs a bias of
    # about one ulp of 1 on that one particle.
    cumulative = np.cumsum(w)
    if cumulative[-1] <= 1.0:
        last = int(np.flatnonzero(w)[-1])
        while cumulative[-1] <= 1.0:
            w[last] += (1.0 - cumulative[-1]) + np.finfo(float).eps
            cumulative = np.cumsum(w)
    return w, cumulative


def resample(
    weights: ArrayLike, rng: np.random.Generator, method: str = "systematic"
) -> np.ndarray:
    """Indices of ``len(weights)`` particles drawn with probability proportional to ``weights``.

    ``"systematic"`` is the low-variance resampler of Thrun et al. (2005),
    the one appendix B uses: a single uniform offset, so every particle ``i``
    is copied ``floor(n w_i)`` or ``ceil(n w_i)`` times. Costs ``O(n log n)``
    in numpy, no Python loop over particles.

    Parameters
    ----------
    weights : array_like, shape (n,)
        Non-negative weights, not all zero (normalised here).
    rng : numpy.random.Generator
        Source of the uniform numbers (one for systematic, ``n`` otherwise).
    method : {"systematic", "stratified", "multinomial"}
        The ``filterpy.monte_carlo`` scheme.

    Returns
    -------
    ndarray of intp, shape (n,)
        Indices into ``weights``, in increasing order for the systematic and
        stratified schemes; the same as filterpy's from the same numbers.

    Examples
    --------
    >>> resample([0.1, 0.6, 0.3], np.random.default_rng(0)).tolist()
    [1, 1, 2]
    """
    w, cumulative = _checked(weights, method)
    n = w.size
    if method == "multinomial":
        cumulative[-1] = 1.0  # as filterpy: round-off cannot leave a draw above the sum
        return np.searchsorted(cumulative, rng.random(n)).astype(np.intp, copy=False)
    # filterpy's positions, (offsets + arange(n)) / n, which increase: one merge finds
    # np.searchsorted(cumulative, positions, side="right") for all of them
    from activetouch.estimators.kernels.resampling import sorted_search

    offsets = np.array([rng.random()]) if method == "systematic" else rng.random(n)
    return sorted_search(cumulative, offsets)


def _rebound(function: Callable, rng: np.random.Generator) -> Callable:
    return types.FunctionType(
        function.__code__,
        {**function.__globals__, "random": rng.random},
        function.__name__,
        function.__defaults__,
        function.__closure__,
    )


def filterpy_resample(
    weights: ArrayLike, rng: np.random.Generator, method: str = "systematic"
) -> np.ndarray:
    """:func:`resample` computed by filterpy's own resampler (the reference implementation).

    filterpy's function runs unchanged, as a copy whose global ``random``
    is ``rng.random``, so it draws the same numbers :func:`resample` draws.

    Examples
    --------
    >>> filterpy_resample([0.1, 0.6, 0.3], np.random.default_rng(0)).tolist()
    [1, 1, 2]
    """
    w, _ = _checked(weights, method)
    # Imported on first use: filterpy's package imports all of filterpy, scipy.stats
    # included (~1 s), which importing activetouch.estimators should not pay for.
    from filterpy import monte_carlo

    function = getattr(monte_carlo, f"{method}_resample")
    return np.asarray(_rebound(function, rng)(w), dtype=np.intp)
