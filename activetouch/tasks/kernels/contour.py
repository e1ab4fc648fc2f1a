"""The contour engine's belief update and marginals, fused in one compiled pass (numba).

:func:`update_contour_beliefs` does, for every slot of
:class:`~activetouch.tasks.contour_batch.ContourEngine`, what its numpy
path (``run(reference=True)``) does with a gather of the tap's likelihood
window, a product and two matrix products over the 1,440-cell beliefs: one
pass over each belief, stored cyclically along "where", multiplies it by
its likelihood row and sums both marginals as it goes.

Those marginals are screened, as the numpy path's are: the engine trusts a
decision only when the marginal is further than
:data:`~activetouch.tasks.contour_batch.SLACK` from its threshold and from
its runner-up, and reruns the episode with the generic loop's arithmetic
otherwise. So the marginals may be summed in any order (the numpy path's
matrix products leave it to the BLAS), and the engine's returns are the
generic loop's either way; the order here is fixed (four partial sums per
"where" row, the rows in storage order for "what", numpy's pairwise sum of
the "where" marginal for the total), so the results do not depend on the
BLAS or on thread settings.
"""

from __future__ import annotations

import numba
import numpy as np

from activetouch.tasks.kernels.focal import _leaf


@numba.njit(cache=True, nogil=True)
def _pairwise(a, plan, stack):  # pragma: no cover - compiled
    """numpy's ``a.sum()`` of a contiguous 1-D array (``plan = pairwise_plan(a.size)``)."""
    top = 0
    for op in range(plan.shape[0]):
        start, n = plan[op, 0], plan[op, 1]
        if n == 0:
            top -= 1
            stack[top - 1] = stack[top - 1] + stack[top]
        else:
            stack[top] = _leaf(a, start, n)
            top += 1
    return stack[0]


@numba.njit(cache=True, nogil=True)
def _near_tie(a, slack):  # pragma: no cover - compiled
    """Whether the largest entry of ``a`` is within ``slack`` of another."""
    top = a[0]
    for i in range(1, a.size):
        if a[i] > top:
            top = a[i]
    count = 0
    for i in range(a.size):
        if a[i] >= top - slack:
            count += 1
    return count > 1


@numba.njit(cache=True, nogil=True)
def update_contour_beliefs(
    p, table, taps, offset, plan, where, what, total, tie_where, tie_what, slack
):  # pragma: no cover - compiled
    """Multiply each slot's belief by its tap's likelihood; its normalised marginals.

    Parameters
    ----------
    p : ndarray, shape (m, n_where, n_what), C-contiguous
        The slots' unnormalised beliefs; row ``f`` of slot ``s`` holds grid
        cell ``(f - offset[s]) mod n_where``. Updated in place (and rescaled
        to a total of 1 where the total fell below 1e-20).
    table : ndarray, shape (n_taps, n_where, n_what)
        :attr:`ContourEngine.probabilities`, in grid order.
    taps : ndarray of intp, shape (m,)
        Each slot's recorded tap.
    offset : ndarray of intp, shape (m,)
        Each slot's cyclic offset.
    plan : ndarray of intp
        :func:`~activetouch.tasks.kernels.focal.pairwise_plan` of ``n_where``.
    where, what : ndarray, shape (m, n_where) and (m, n_what)
        Filled with the normalised marginals, "where" in grid order.
    total : ndarray, shape (m,)
        Filled with each belief's total after the update (1 where rescaled).
    tie_where, tie_what : ndarray of bool, shape (m,)
        Filled with whether each marginal's top is within ``slack`` of another entry.
    """
    m, n_where, n_what = p.shape
    stack = np.empty(plan.shape[0])
    for s in range(m):
        t, o = taps[s], offset[s]
        w = what[s]
        w[:] = 0.0
        for f in range(n_where):
            g = (f - o) % n_where
            prow, lrow = p[s, f], table[t, g]
            a0 = a1 = a2 = a3 = 0.0
            j = 0
            while j + 4 <= n_what:
                v0 = prow[j] * lrow[j]
                v1 = prow[j + 1] * lrow[j + 1]
                v2 = prow[j + 2] * lrow[j + 2]
                v3 = prow[j + 3] * lrow[j + 3]
                prow[j], prow[j + 1], prow[j + 2], prow[j + 3] = v0, v1, v2, v3
                w[j] += v0
                w[j + 1] += v1
                w[j + 2] += v2
                w[j + 3] += v3
                a0 += v0
                a1 += v1
                a2 += v2
                a3 += v3
                j += 4
            acc = (a0 + a1) + (a2 + a3)
            while j < n_what:
                v = prow[j] * lrow[j]
                prow[j] = v
                w[j] += v
                acc += v
                j += 1
            where[s, g] = acc
        tot = _pairwise(where[s], plan, stack)
        inverse = 1.0 / tot
        for g in range(n_where):
            where[s, g] *= inverse
        for j in range(n_what):
            w[j] *= inverse
        if tot < 1e-20:
            for f in range(n_where):
                for j in range(n_what):
                    p[s, f, j] *= inverse
            tot = 1.0
        total[s] = tot
        tie_where[s] = _near_tie(where[s], slack)
        tie_what[s] = _near_tie(w, slack)
