"""The focal engine's episodes, one at a time, in one compiled loop (numba).

:func:`run_focal_episodes` runs what
:class:`~activetouch.tasks.focal_batch.FocalEngine` runs with array
operations over slots of episodes (its numpy path, ``reference=True``), one
episode after another with the episode's 500-double belief in cache: a tap
is a product with the likelihood row, its sum, the division by it and one
pass that sums both marginals, all in the belief's few kilobytes. Every number that feeds
a decision or is returned is computed in numpy's order of operations:

- the normalising sum ``belief.sum(axis=(1, 2))`` over a C-contiguous belief
  is numpy's pairwise summation of the 500 cells in storage order
  (:func:`~activetouch.beliefs.kernels.pairwise_plan`);
- the "what" marginal ``belief.sum(axis=1)`` adds the "where" rows one after
  another, and the "where" marginal ``belief.sum(axis=2)`` adds a row's
  cells left to right (numpy's reduction loops for those axes);
- division, product, :func:`numpy.rint`, :func:`numpy.clip` and
  :func:`numpy.argmax` (first maximum; a NaN counts as the maximum) as numpy
  does them.

The kernel is compiled once per machine (``cache=True``; a few seconds) and
runs on the calling thread only (no ``parallel``, no thread pool; it
releases the GIL, so the engine's ``workers`` still split episodes over
threads).
"""

from __future__ import annotations

import numba
import numpy as np

# numpy's summation order and argmax, shared with the grid belief's kernels
from activetouch.beliefs.kernels import _argmax, pairwise_sum


@numba.njit(cache=True, nogil=True)
def _product_sum(belief, row, plan, stack):  # pragma: no cover - compiled
    """``belief *= row``, returning numpy's pairwise sum of the products (:func:`pairwise_sum`)."""
    for c in range(belief.size):
        belief[c] = belief[c] * row[c]
    return pairwise_sum(belief, plan, stack)


@numba.njit(cache=True, nogil=True)
def _searchsorted(a, x):  # pragma: no cover - compiled
    """``np.searchsorted(a, x)`` (side "left") for sorted ``a`` and a number ``x``."""
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, nogil=True)
def _nearest(positions, x):  # pragma: no cover - compiled
    """``ReplayWorld.nearest`` of one position: searchsorted, clipped, the nearer neighbour."""
    p = positions.size
    if p == 1:
        return 0
    j = min(max(_searchsorted(positions, x), 1), p - 1)
    return j - 1 if abs(x - positions[j - 1]) <= abs(positions[j] - x) else j


@numba.njit(cache=True, nogil=True)
def _marginals(belief, n_where, n_what, where, what):  # pragma: no cover - compiled
    """``where[:] = belief.sum(axis=2)``, ``what[:] = belief.sum(axis=1)`` in numpy's order.

    numpy adds a row's cells left to right and the rows one after another;
    up to 8 "what" classes are summed in registers, in one pass.
    """
    if n_what > 8:
        what[:] = 0.0
        for i in range(n_where):
            s = 0.0
            for j in range(n_what):
                v = belief[i * n_what + j]
                s += v
                what[j] += v
            where[i] = s
        return
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    for i in range(n_where):
        c = i * n_what
        v = belief[c]
        s = 0.0 + v
        a0 += v
        if n_what > 1:
            v = belief[c + 1]
            s += v
            a1 += v
        if n_what > 2:
            v = belief[c + 2]
            s += v
            a2 += v
        if n_what > 3:
            v = belief[c + 3]
            s += v
            a3 += v
        if n_what > 4:
            v = belief[c + 4]
            s += v
            a4 += v
        if n_what > 5:
            v = belief[c + 5]
            s += v
            a5 += v
        if n_what > 6:
            v = belief[c + 6]
            s += v
            a6 += v
        if n_what > 7:
            v = belief[c + 7]
            s += v
            a7 += v
        where[i] = s
    what[0] = a0
    if n_what > 1:
        what[1] = a1
    if n_what > 2:
        what[2] = a2
    if n_what > 3:
        what[3] = a3
    if n_what > 4:
        what[4] = a4
    if n_what > 5:
        what[5] = a5
    if n_what > 6:
        what[6] = a6
    if n_what > 7:
        what[7] = a7


@numba.njit(cache=True, nogil=True)
def run_focal_episodes(
    likelihood,
    positions,
    group_of,
    n_groups,
    sizes,
    starts,
    order,
    plan,
    centres,
    spacing,
    thresholds,
    focal_points,
    classes,
    x0,
    uniforms,
    max_steps,
    taps,
    decided,
    seen_p,
    seen_k,
):  # pragma: no cover - compiled
    """Run every episode of a focal batch; fill ``taps`` and ``decided`` (and the records).

    Parameters
    ----------
    likelihood : ndarray, shape (n_taps, n_where * n_what)
        :attr:`FocalEngine.probabilities`, one C-contiguous row per recorded tap.
    positions, group_of, n_groups, sizes, starts, order
        :meth:`ReplayWorld.lookup_tables` of the replay world.
    plan : ndarray of intp, shape (ops, 2)
        :func:`~activetouch.beliefs.kernels.pairwise_plan` of ``n_where * n_what`` cells.
    centres : ndarray, shape (n_where,)
        The "where" cell centres, mm; ``spacing`` their spacing, mm.
    thresholds, focal_points, classes, x0 : ndarray, shape (n,)
        Each episode's threshold, focal point (mm), true class index and start (mm).
    uniforms : ndarray, shape (n, max_steps)
        The recording picks, :attr:`EpisodeDraws.uniforms`.
    max_steps : int
        Decision forced at this many taps.
    taps, decided : ndarray of intp, shape (n,)
        Filled with each episode's decision time and decided class index.
    seen_p, seen_k : ndarray, shape (n, max_steps) or (0, 0)
        When not empty, filled with the MAP class's marginal probability and
        index after every tap (left as they are after the decision).
    """
    n_where = centres.size
    n_cells = likelihood.shape[1]
    n_what = n_cells // n_where
    fill = 1.0 / n_cells
    lowest, highest = positions[0], positions[positions.size - 1]
    record = seen_p.shape[0] > 0
    belief = np.empty(n_cells)
    where = np.empty(n_where)
    what = np.empty(n_what)
    stack = np.empty(plan.shape[0])
    for e in range(thresholds.size):
        belief[:] = fill
        x = x0[e]
        for step in range(1, max_steps + 1):
            # ReplayWorld.lookup
            group = classes[e] * n_groups + group_of[_nearest(positions, x)]
            count = sizes[group]
            pick = min(int(uniforms[e, step - 1] * count), count - 1)
            row = likelihood[order[starts[group] + pick]]
            total = _product_sum(belief, row, plan, stack)
            for c in range(n_cells):
                belief[c] = belief[c] / total
            _marginals(belief, n_where, n_what, where, what)
            best = _argmax(what)
            if record:
                seen_p[e, step - 1] = what[best]
                seen_k[e, step - 1] = best
            if what[best] >= thresholds[e] or step == max_steps:
                taps[e], decided[e] = step, best
                break
            # ActiveFocal's move in whole cells, and the world's clip to its recorded range
            cells = np.rint((focal_points[e] - centres[_argmax(where)]) / spacing)
            x = x + spacing * cells
            x = x if x > lowest else lowest
            x = x if x < highest else highest
            shift = int(min(max(cells, -n_where), n_where)) * n_what
            if shift > 0:
                # cell g takes cell g - shift; the first cells take the uniform prior mass
                for c in range(n_cells - 1, shift - 1, -1):
                    belief[c] = belief[c - shift]
                belief[:shift] = fill
            elif shift < 0:
                for c in range(n_cells + shift):
                    belief[c] = belief[c - shift]
                belief[n_cells + shift :] = fill
