"""Policy parameter vectors: checking a task's ``theta`` against its box."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def check_thetas(
    thetas: ArrayLike, bounds: tuple[np.ndarray, np.ndarray], names: tuple[str, ...]
) -> np.ndarray:
    """Return ``thetas`` as an ``(n, d)`` array inside ``bounds``, or raise ``ValueError``.

    Values within 1e-9 outside the box (round-off of an optimiser's mapping)
    are clipped onto it.

    Parameters
    ----------
    thetas : array_like, shape (d,) or (n, d)
        Policy parameters.
    bounds : (ndarray, ndarray)
        The task's ``param_bounds``, each of shape (d,).
    names : tuple of str
        The parameters' names, for the error messages.

    Examples
    --------
    >>> check_thetas([0.5, -20.0], (np.array([0.0, -40.0]), np.array([1.0, 0.0])), ("t", "f"))
    array([[  0.5, -20. ]])
    """
    lo, hi = bounds
    if type(thetas) is np.ndarray and thetas.shape == lo.shape and thetas.dtype == np.float64:
        return _check_one(thetas, lo, hi, names)
    t = np.asarray(thetas, dtype=float)
    t = t.reshape(1, -1) if t.ndim == 1 else np.atleast_2d(t)
    # the reductions without ndarray.all/any's Python wrappers: a policy is built per episode
    if t.ndim != 2 or t.shape[1] != lo.size or not np.logical_and.reduce(np.isfinite(t), None):
        raise ValueError(
            f"theta must be finite ({', '.join(names)}) values, got shape {np.shape(thetas)}"
        )
    bad = (t < lo - 1e-9) | (t > hi + 1e-9)
    if np.logical_or.reduce(bad, None):
        outside = bad.any(axis=1)
        raise ValueError(
            f"theta {t[outside][0].tolist()} is outside the bounds {lo.tolist()}..{hi.tolist()}"
        )
    # np.clip's values (max, then min), without its per-call checks
    return np.minimum(np.maximum(t, lo), hi)


def _check_one(
    theta: np.ndarray, lo: np.ndarray, hi: np.ndarray, names: tuple[str, ...]
) -> np.ndarray:
    """:func:`check_thetas` of one ``(d,)`` float64 vector in plain Python (a policy per episode).

    The same comparisons and the same clipped values: for finite numbers
    ``np.maximum(v, low)`` is ``v if v > low else low`` (of two equal
    numbers, -0.0 and 0.0, it returns the second), and ``np.minimum`` alike.
    """
    values, lows, highs = theta.tolist(), lo.tolist(), hi.tolist()
    if not all(map(math.isfinite, values)):
        return check_thetas(theta.reshape(1, -1), (lo, hi), names)  # raises, with its message
    out = []
    for v, low, high in zip(values, lows, highs, strict=True):
        if v < low - 1e-9 or v > high + 1e-9:
            return check_thetas(theta.reshape(1, -1), (lo, hi), names)  # raises
        v = v if v > low else low
        out.append(v if v < high else high)
    return np.array([out])
