"""DIRECT (Jones, Perttunen and Stuckman 1993) with each iteration's points evaluated as one batch.

SciPy's ``scipy.optimize.direct`` calls the objective once per point, so a
cheap vectorised function (a GP posterior: one matrix product for many
points) pays Python's call overhead a thousand times per search. DIRECT's
original algorithm samples all of an iteration's potentially optimal
hyperrectangles before it divides any of them, so nothing is lost by
evaluating those points together: :func:`batched_direct` takes
``f(points (m, d)) -> values (m,)`` and calls it once per iteration.

It is the original (not the locally biased) DIRECT on the unit cube:
rectangles are measured by their centre-to-vertex distance, the
potentially optimal ones are the lower-right convex hull of (size, value)
with Jones's ``epsilon`` condition, and a rectangle is trisected along its
longest sides in the order of the best value sampled along each. Its
candidates differ from SciPy's (a different implementation of the same
method: tie-breaking, the size measure of DIRECT 2.0's code), so it is an
opt-in (``Direct(batched=True)``), not the default.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

__all__ = ["batched_direct"]


def _potentially_optimal(groups: list[tuple[float, float]], f_min: float, eps: float) -> list[int]:
    """Positions in ``groups`` of the potentially optimal rectangles.

    ``groups`` holds each size's best rectangle as (size, value), in increasing size;
    ``f_min`` is the best value. A group's best is potentially optimal if some slope
    ``K > 0`` puts it on the lower-right convex hull of all (size, value) pairs with
    ``value - K size <= f_min - eps |f_min|`` (Jones et al. 1993, definition 3.1).
    """
    chosen = []
    target = f_min - eps * abs(f_min)
    for j, (d, f) in enumerate(groups):
        low = -math.inf
        for d_i, f_i in groups[:j]:
            low = max(low, (f - f_i) / (d - d_i))
        high = math.inf
        for d_i, f_i in groups[j + 1 :]:
            high = min(high, (f_i - f) / (d_i - d))
        if low <= high and high > 0.0 and (high == math.inf or f - high * d <= target):
            chosen.append(j)
    return chosen


def batched_direct(
    f: Callable[[np.ndarray], np.ndarray],
    dim: int,
    maxfun: int,
    eps: float = 1e-4,
    maxiter: int = 10_000,
) -> tuple[np.ndarray, float, int]:
    """Minimise ``f`` over the unit cube ``[0, 1]^dim`` by DIRECT, one call of ``f`` per iteration.

    Parameters
    ----------
    f : callable
        ``f(points)`` with points (m, dim) in the unit cube, returning the (m,) values to minimise.
    dim : int
        Number of parameters.
    maxfun : int
        Evaluation budget: no iteration starts once it is spent (the last may exceed it by
        the points of one iteration).
    eps : float
        Jones's ``epsilon``: how much a rectangle must promise to improve on the best value.
    maxiter : int
        Iteration limit.

    Returns
    -------
    x : ndarray (dim,)
        The best point evaluated.
    value : float
        Its value.
    evaluations : int
        Points evaluated.

    Examples
    --------
    >>> def f(u):
    ...     return np.sum((u - [0.3, 0.7]) ** 2, axis=1)
    >>> x, value, n = batched_direct(f, 2, maxfun=300)
    >>> bool(np.allclose(x, [0.3, 0.7], atol=1e-2)), n >= 300
    (True, True)
    """
    # a rectangle: its centre, how often each side was divided (side 3^-level) and its value
    # (the per-iteration work is a few dozen rectangles, cheaper in plain Python than in
    # NumPy calls); rectangles of one shape (the sorted levels) share a size and a heap of
    # (value, index), whose top is that size's candidate
    centres: list[list[float]] = [[0.5] * dim]
    levels: list[list[int]] = [[0] * dim]
    values = [float(np.asarray(f(np.array(centres)), dtype=float).reshape(-1)[0])]
    heaps: dict[tuple[int, ...], list[tuple[float, int]]] = {(0,) * dim: [(values[0], 0)]}
    best = 0
    for _ in range(maxiter):
        if len(values) >= maxfun:
            break
        shapes = sorted(
            (math.sqrt(sum(9.0**-k for k in shape)), shape) for shape, h in heaps.items() if h
        )
        picked = _potentially_optimal(
            [(d, heaps[shape][0][0]) for d, shape in shapes], values[best], eps
        )
        parents = [heapq.heappop(heaps[shapes[j][1]])[1] for j in picked]
        # every chosen rectangle samples c +- delta e_i along each of its longest sides
        points, sides = [], []
        for parent in parents:
            level, centre = levels[parent], centres[parent]
            shortest = min(level)
            delta = 3.0 ** -(shortest + 1)
            axes = [i for i in range(dim) if level[i] == shortest]
            sides.append(axes)
            for i in axes:
                for sign in (delta, -delta):
                    point = centre.copy()
                    point[i] += sign
                    points.append(point)
        new = np.asarray(f(np.array(points)), dtype=float).reshape(-1).tolist()
        # divide each along its sides in the order of their best sample, each division
        # leaving its two new centres with the sides divided so far
        at = 0
        for parent, axes in zip(parents, sides, strict=True):
            block = new[at : at + 2 * len(axes)]
            order = sorted(range(len(axes)), key=lambda k: min(block[2 * k], block[2 * k + 1]))
            level = levels[parent].copy()
            for k in order:
                level[axes[k]] += 1
                shape = tuple(sorted(level))
                for s in (0, 1):
                    index = len(values)
                    centres.append(points[at + 2 * k + s])
                    levels.append(level.copy())
                    values.append(block[2 * k + s])
                    heapq.heappush(heaps.setdefault(shape, []), (values[index], index))
                    if values[index] < values[best]:
                        best = index
            levels[parent] = level
            heapq.heappush(heaps.setdefault(tuple(sorted(level)), []), (values[parent], parent))
            at += 2 * len(axes)
    return np.array(centres[best]), values[best], len(values)
