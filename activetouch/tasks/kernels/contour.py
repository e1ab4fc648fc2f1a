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

:func:`contour_step` is the engine's whole step but for NumPy's
trigonometry (its default path): the world's look-up, that update, the
follower's decision, the bookkeeping, restarts, shifts and slot refills,
every operation the numpy loop's in its order; :func:`move_slots` applies
the moves with NumPy's ``cos`` and ``sin``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from activetouch.beliefs.kernels import _argmax, pairwise_sum
from activetouch.tasks.kernels.focal import _nearest, _searchsorted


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
def _normalise(p, s, where, what, tot):  # pragma: no cover - compiled
    """Slot ``s``'s marginals divided by its belief's total ``tot``; the total to keep.

    Where ``tot`` fell below 1e-20 the belief ``p[s]`` is divided by it too,
    and its total is then 1.
    """
    inverse = 1.0 / tot
    for g in range(where.size):
        where[g] *= inverse
    for j in range(what.size):
        what[j] *= inverse
    if tot < 1e-20:
        for f in range(p.shape[1]):
            for j in range(p.shape[2]):
                p[s, f, j] *= inverse
        return 1.0
    return tot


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
        :func:`~activetouch.beliefs.kernels.pairwise_plan` of ``n_where``.
    where, what : ndarray, shape (m, n_where) and (m, n_what)
        Filled with the normalised marginals, "where" in grid order.
    total : ndarray, shape (m,)
        Filled with each belief's total after the update (1 where rescaled).
    tie_where, tie_what : ndarray of bool, shape (m,)
        Filled with whether each marginal's top is within ``slack`` of another entry.
    """
    m = p.shape[0]
    stack = np.empty(plan.shape[0])
    for s in range(m):
        w = what[s]
        tot = _update_slot(p, s, table, taps[s], offset[s], plan, stack, where[s], w)
        total[s] = _normalise(p, s, where[s], w, tot)
        tie_where[s] = _near_tie(where[s], slack)
        tie_what[s] = _near_tie(w, slack)


_DEGREES = 180.0 / np.pi
"""``np.degrees``'s factor (NumPy multiplies by ``180 / pi``; checked in the tests)."""
_RADIANS = np.pi / 180.0
"""``np.radians``'s factor."""
_HALF_PI = np.pi / 2


@numba.njit(cache=True, nogil=True)
def np_mod(a, b):  # pragma: no cover - compiled
    """NumPy's float ``a % b`` (``npy_divmod``): ``fmod``, moved to the sign of ``b``."""
    mod = np.fmod(a, b)
    if b == 0.0:
        return mod
    if mod != 0.0:
        if (b < 0.0) != (mod < 0.0):
            mod += b
    else:
        mod = math.copysign(0.0, b)
    return mod


@numba.njit(cache=True, nogil=True)
def _circular_distance(c, a):  # pragma: no cover - compiled
    """``|((c - a + 180) mod 360) - 180|``, in NumPy's order of operations."""
    return abs(np_mod(c - a + 180.0, 360.0) - 180.0)


@numba.njit(cache=True, nogil=True)
def _nearest_class(classes, neighbours, a):  # pragma: no cover - compiled
    """:meth:`ContourWorld.nearest_class` of one angle (degrees)."""
    n = classes.size
    if not neighbours:
        best, k = _circular_distance(classes[0], a), 0
        for i in range(1, n):
            d = _circular_distance(classes[i], a)
            if d < best:
                best, k = d, i
        return k
    above = _searchsorted(classes, a)
    below, above = (above - 1) % n, above % n
    d_below, d_above = _circular_distance(classes[below], a), _circular_distance(classes[above], a)
    if d_below < d_above:
        return below
    if d_above < d_below:
        return above
    return min(below, above)


@numba.njit(cache=True, nogil=True)
def _update_slot(p, s, table, t, o, plan, stack, where, w):  # pragma: no cover - compiled
    """Slot ``s``'s update by tap ``t`` (offset ``o``); its marginals (unnormalised) and total."""
    n_where, n_what = p.shape[1], p.shape[2]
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
        where[g] = acc
    return pairwise_sum(where, plan, stack)


@numba.njit(cache=True, nogil=True)
def move_slots(m, xy, moving, length, cos, sin, centre, d):  # pragma: no cover - compiled
    """The followers' moves (``xy += length (cos, sin)`` where ``moving``); ``d = xy - centre``."""
    for s in range(m):
        if moving[s]:
            xy[s, 0] += length[s] * cos[s]
            xy[s, 1] += length[s] * sin[s]
        d[s, 0] = xy[s, 0] - centre[0]
        d[s, 1] = xy[s, 1] - centre[1]


@numba.njit(cache=True, nogil=True)
def contour_step(
    m,
    polar,
    hyp,
    slots_i,
    xy,
    normal,
    moving,
    angle,
    length,
    p,
    offset,
    total,
    world_f,
    classes,
    neighbours,
    positions,
    group_of,
    n_groups,
    sizes,
    starts,
    order,
    table,
    plan,
    where_values,
    what_values,
    policy_f,
    policy_i,
    thr,
    off,
    u,
    start,
    upcoming,
    taps,
    active,
    track,
    unsure,
    slack,
):  # pragma: no cover - compiled
    """One step of :class:`~activetouch.tasks.contour_batch.ContourEngine`'s loop, every slot.

    Given each slot's ``polar = arctan2(dy, dx)`` and ``hyp = hypot(dx, dy)``
    (computed with NumPy, as the world does), for each of the ``m`` slots:
    the world's look-up (tangent angle, radial position, nearest class and
    recording), the belief's update and marginals (as
    :func:`update_contour_beliefs`), the follower's decision, the
    bookkeeping of the episode's terms, the restart or shift of the belief,
    and the move to make next (``angle``, ``length`` where ``moving``; its
    cosine and sine are NumPy's, applied by :func:`move_slots`); a finished
    episode's slot takes the next episode (``upcoming[0]``), and with none
    left the finished slots are dropped (the others moved down, in order).
    Every operation is the one the numpy loop does, in its order. Returns
    the number of slots still running.

    ``slots_i`` columns: episode, taps so far, taps of the current
    correction sequence, iteration, correction sequences ended.
    ``world_f``: radius, edge position. ``policy_f``: focal point, step,
    "where" spacing. ``policy_i``: iterations, max corrections, max taps.
    """
    n_where, n_what = p.shape[1], p.shape[2]
    size = n_where * n_what
    radius, edge = world_f[0], world_f[1]
    focal, step, spacing = policy_f[0], policy_f[1], policy_f[2]
    iterations, max_corrections, max_taps = policy_i[0], policy_i[1], policy_i[2]
    n = thr.size
    stack = np.empty(plan.shape[0])
    where, what = np.empty(n_where), np.empty(n_what)
    alive = np.ones(m, dtype=np.bool_)
    dropped = 0
    for s in range(m):
        e = slots_i[s, 0]
        # the world: ContourWorld.state_of, nearest_class, ReplayWorld.lookup
        a = np_mod(polar[s] * _DEGREES + 90.0, 360.0)
        r = hyp[s] - radius + edge
        k = _nearest_class(classes, neighbours, a)
        group = k * n_groups + group_of[_nearest(positions, r)]
        count = sizes[group]
        pick = min(int(u[e, 2 + slots_i[s, 1]] * count), count - 1)
        tap = order[starts[group] + pick]
        # the belief
        tot = _update_slot(p, s, table, tap, offset[s], plan, stack, where, what)
        total[s] = _normalise(p, s, where, what, tot)
        tie_where, tie_what = _near_tie(where, slack), _near_tie(what, slack)
        # the follower's decision (ContourFollower.decide)
        slots_i[s, 1] += 1
        tapped = slots_i[s, 1]
        best_where, best_what = _argmax(where), _argmax(what)
        p_best = what[best_what]
        est_where, est_what = where_values[best_where], what_values[best_what]
        t = thr[e]
        slots_i[s, 2] += 1
        iteration, ends = slots_i[s, 3], slots_i[s, 4]
        limit = slots_i[s, 2] == max_corrections
        end = (p_best >= t) or limit
        final = end and iteration == iterations
        forced = (not end) and tapped >= max_taps
        ended = end or forced
        scored = ended and ends > 0
        predict = end and not final
        correct = not ended
        first = correct and iteration == 0
        doubt = ((not limit) and abs(p_best - t) <= slack) or (tie_what and (predict or first))
        doubt = doubt or (tie_where and (correct or scored))
        if doubt:
            unsure[e] = True
        if scored:
            track[e] += abs(est_where - focal)
        if ended:
            slots_i[s, 4] = ends + 1
        moving[s] = predict or correct
        if predict:
            slots_i[s, 3] = iteration + 1
            slots_i[s, 2] = 0
            direction = (est_what + off[e]) * _RADIANS
            normal[s] = direction - _HALF_PI
            angle[s], length[s] = direction, step
            p[s] = 1.0
            offset[s] = 0
        if correct:
            if iteration == 0:
                normal[s] = est_what * _RADIANS - _HALF_PI
            delta = focal - est_where
            angle[s], length[s] = normal[s], delta
            active[e] += abs(delta)
            cells = int(np.rint(delta / spacing))
            if cells != 0:
                o = (offset[s] - cells) % n_where
                offset[s] = o
                fill = tot / size
                c = min(abs(cells), n_where)
                for i in range(c):
                    g = i if cells > 0 else n_where - 1 - i
                    p[s, (g + o) % n_where] = fill
        if final or forced:
            taps[e] = tapped
            if upcoming[0] < n:
                new = upcoming[0]
                upcoming[0] = new + 1
                slots_i[s, 0] = new
                slots_i[s, 1:] = 0
                xy[s, 0], xy[s, 1] = start[new, 0], start[new, 1]
                normal[s] = -_HALF_PI
                p[s] = 1.0
                offset[s] = 0
            else:
                alive[s] = False
                dropped += 1
    if dropped:
        k = 0
        for s in range(m):
            if not alive[s]:
                continue
            if k != s:
                slots_i[k] = slots_i[s]
                xy[k] = xy[s]
                normal[k], moving[k] = normal[s], moving[s]
                angle[k], length[k] = angle[s], length[s]
                p[k] = p[s]
                offset[k], total[k] = offset[s], total[s]
            k += 1
    return m - dropped
