"""Many contour-following episodes at once: a histogram filter on the contour world, vectorised."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs import GridAxis
from activetouch.policies import check_threshold
from activetouch.tasks.replay import ReplayWorld


class ContourWorld(Protocol):
    """What the engine reads from a :class:`~activetouch.tasks.contour.ContourWorld`.

    Written as a protocol so that this module does not import the task
    module (which builds the engine).
    """

    replay: ReplayWorld

    def lookup(self, xy: ArrayLike, u: ArrayLike) -> np.ndarray: ...

    def start_positions(self, uniforms: ArrayLike) -> np.ndarray: ...


@dataclass(frozen=True)
class ContourDraws:
    """Everything random about a batch of contour-following episodes, drawn up front.

    An episode of the generic loop draws, from its generator, two uniforms
    when the world resets (the start's polar angle and radial jitter) and
    one at every tap (the pick among repeated recordings). Row ``i`` holds
    those doubles of episode ``i`` in that order, so draws made with
    :meth:`per_episode` replay the generic loop's episodes exactly.

    Attributes
    ----------
    uniforms : ndarray, shape (n, 2 + max_taps)
        Uniform draws in [0, 1): start angle, start jitter, then one per tap.
    """

    uniforms: np.ndarray

    @classmethod
    def sample(cls, n: int, max_taps: int, rng: np.random.Generator) -> ContourDraws:
        """Draws of ``n`` episodes from one generator."""
        return cls(rng.random((n, 2 + max_taps)))

    @classmethod
    def per_episode(cls, generators: list[np.random.Generator], max_taps: int) -> ContourDraws:
        """Each generator's episode: the doubles the generic loop would draw from it."""
        u = np.empty((len(generators), 2 + max_taps))
        for row, g in zip(u, generators, strict=True):
            g.random(out=row)
        return cls(u)

    def check(self, n: int, max_taps: int) -> None:
        """Raise ``ValueError`` unless these are draws of ``n`` episodes of ``max_taps`` taps."""
        if self.uniforms.shape != (n, 2 + max_taps):
            raise ValueError(
                f"contour draws have shape {self.uniforms.shape}; expected ({n}, {2 + max_taps})"
            )


@dataclass(frozen=True)
class ContourBatch:
    """Outcome of a batch of contour-following episodes (eq. 4.1 terms, one entry per episode).

    Attributes
    ----------
    taps : ndarray of int
        ``N_taps``.
    active_length : ndarray
        ``L_active``, mm.
    tracking_error : ndarray
        ``E_track``, mm.
    rerun : ndarray of bool
        Episodes that the fast arithmetic could not decide with certainty and
        that were run again with the generic loop's (see :class:`ContourEngine`).
    """

    taps: np.ndarray
    active_length: np.ndarray
    tracking_error: np.ndarray
    rerun: np.ndarray

    def returns(self, a: float, b: float, g: float) -> np.ndarray:
        """``-(a N_taps + b L_active + g E_track)`` of every episode (eq. 4.1)."""
        return -(a * self.taps + b * self.active_length + g * self.tracking_error)


@dataclass(frozen=True)
class ContourPolicy:
    """What the engine needs of the contour followers besides their parameters.

    Attributes
    ----------
    focal_point : float
        Radial position the corrections aim at, mm.
    step : float
        Prediction step length, mm.
    iterations, max_corrections : int
        See :class:`~activetouch.policies.contour.ContourFollower`.
    """

    focal_point: float
    step: float
    iterations: int
    max_corrections: int

    @property
    def max_taps(self) -> int:
        """The most taps an episode can take."""
        return (self.iterations + 1) * self.max_corrections


def _outcome_arrays(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Zeroed ``(taps, active length, tracking error, unsure)`` of ``n`` episodes."""
    return np.zeros(n, dtype=np.intp), np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)


class ContourEngine:
    """Many contour-following episodes at once: a histogram filter on a contour world.

    This is :func:`~activetouch.tasks.run_episode` with a
    :class:`~activetouch.estimators.HistogramFilter` over (radial position,
    angle) (deterministic shift, uniform fill of the cells shifted in,
    restarted after every prediction move), a
    :class:`~activetouch.policies.contour.ContourFollower` and a
    :class:`~activetouch.tasks.contour.ContourWorld`, written as array
    operations over episodes streamed through a fixed set of slots.

    Beliefs are kept as probabilities: an update multiplies by a tap's
    likelihood row (tabulated once as probabilities), a restart sets the
    belief to ones, and no exponential is taken per tap. The generic loop
    keeps log probabilities and normalises with a log-sum-exp, so the two
    marginals differ in the last bits (about 1e-12 relative). Every
    decision the policy takes from them (threshold reached; MAP angle; MAP
    position) is therefore the same unless a marginal lies within
    :data:`SLACK` of the threshold or of its runner-up; such an episode is
    run again with the generic loop's arithmetic (log space, in the same
    order of operations, :meth:`run` with ``exact=True``), so every episode
    is the generic loop's, bit for bit. Where a correction sequence could
    drive a cell's probability out of a double's normal range (a likelihood
    table whose rows span more than about ``590 / max_corrections`` nats,
    :data:`_SPAN_LIMIT`), all episodes take the exact arithmetic.

    Beliefs are stored cyclically along "where", so that a shift moves no
    data: it changes the slot's offset and fills the cells it brings in.

    Parameters
    ----------
    world : ContourWorld
        The disk and its recorded edge taps.
    likelihood : ndarray, shape (n_taps, len(where) * len(what))
        Log-likelihood of every recorded tap under every grid cell
        (``where`` major), as the filter's tabulated observation model holds it.
    where, what : GridAxis
        The filter's grid: radial position (mm) and tangent angle (degrees).
    slots : int
        Episodes in flight at once.

    Examples
    --------
    A disk edge recorded at three radial positions and four angles, each
    tap most likely under its own cell (``ContourTask.engine`` is the real one):

    >>> from activetouch.tasks.contour import ContourWorld
    >>> from activetouch.tasks.replay import ReplayWorld
    >>> where, what = np.tile([8.0, 10.0, 12.0], 4), np.repeat([0.0, 90.0, 180.0, 270.0], 3)
    >>> cells = 4 * np.searchsorted([8.0, 10.0, 12.0], where) + what // 90
    >>> table = np.where(np.arange(12) == cells[:, None].astype(int), 0.0, -2.0)
    >>> world = ContourWorld(ReplayWorld(where, what, np.eye(12), what_name="angle"), 54.0)
    >>> engine = ContourEngine(world, table, GridAxis("position", [8.0, 10.0, 12.0]),
    ...                        GridAxis("angle", [0.0, 90.0, 180.0, 270.0]))
    >>> batch = engine.run([0.5, 0.99], 0.0, ContourPolicy(10.0, 5.0, 3, 4),
    ...                    rng=np.random.default_rng(0))
    >>> batch.taps, batch.rerun
    (array([ 4, 16]), array([False, False]))
    """

    def __init__(
        self,
        world: ContourWorld,
        likelihood: np.ndarray,
        where: GridAxis,
        what: GridAxis,
        slots: int = 256,
    ) -> None:
        table = np.asarray(likelihood, dtype=float)
        n_taps, shape = world.replay.features.shape[0], (len(where), len(what))
        if table.shape != (n_taps, shape[0] * shape[1]):
            raise ValueError(
                f"likelihood table has shape {table.shape}; expected ({n_taps}, "
                f"{shape[0] * shape[1]})"
            )
        if int(slots) < 1:
            raise ValueError(f"slots must be >= 1, got {slots}")
        self.world, self.where, self.what, self.slots = world, where, what, int(slots)
        self.log_likelihood = table.reshape(-1, *shape)
        top = table.max(axis=1, keepdims=True)
        # each row scaled so its largest entry is 1: the update is then a product
        self.probabilities = np.exp(table - top).reshape(-1, *shape)
        self.span = float(np.max(top[:, 0] - table.min(axis=1)))
        """The widest likelihood row, nats: bounds how fast a belief can sharpen."""

    def run(
        self,
        thresholds: ArrayLike,
        offsets: ArrayLike,
        policy: ContourPolicy,
        rng: np.random.Generator | None = None,
        draws: ContourDraws | None = None,
        exact: bool = False,
        reference: bool = False,
    ) -> ContourBatch:
        """One episode per (threshold, offset) pair, many at a time.

        Parameters
        ----------
        thresholds, offsets : array_like, shape (n,)
            Decision thresholds (in (0, 1]) and prediction offsets (degrees),
            broadcast together.
        policy : ContourPolicy
            Focal point, step and episode length of the followers.
        rng : numpy.random.Generator, optional
            Draws every episode's :class:`ContourDraws` (unless ``draws`` is given).
        draws : ContourDraws, optional
            The episodes' random draws, e.g. one generator's per episode.
        exact : bool
            Run every episode with the generic loop's arithmetic (log
            probabilities, log-sum-exp normalisation) instead of screening
            the fast one; the results are the same, several times slower.
        reference : bool
            Screen the fast arithmetic's marginals computed with numpy
            (a gather, a product and matrix products per tap) instead of
            the compiled kernel
            (:func:`~activetouch.tasks.kernels.contour.update_contour_beliefs`),
            kept to check and time the kernel against; the returns are the same.
        """
        thr, off = np.broadcast_arrays(
            np.asarray(thresholds, dtype=float), np.asarray(offsets, dtype=float)
        )
        thr, off = thr.ravel(), off.ravel()
        bad = ~((thr > 0.0) & (thr <= 1.0))
        if bad.any():
            check_threshold(thr[bad][0])
        if not np.all(np.isfinite(off)):
            raise ValueError("prediction offsets must be finite")
        n = thr.size
        if draws is None:
            if rng is None:
                raise ValueError("give either rng or draws")
            draws = ContourDraws.sample(n, policy.max_taps, rng)
        draws.check(n, policy.max_taps)
        u = draws.uniforms
        cells = len(self.where) * len(self.what)
        safe = policy.max_corrections * self.span + np.log(cells) < _SPAN_LIMIT
        if exact or not safe:
            beliefs: _Beliefs = _LogBeliefs(self.log_likelihood, min(self.slots, n))
        else:
            fast = _ProbabilityBeliefs if reference else _CompiledBeliefs
            beliefs = fast(self.probabilities, min(self.slots, n))
        world = self._compiled_world() if isinstance(beliefs, _CompiledBeliefs) else None
        if world is not None:
            taps, active, track, unsure = self._compiled_episodes(world, thr, off, policy, u)
        else:
            taps, active, track, unsure = self._episodes(beliefs, thr, off, policy, u)
        if unsure.any():
            again = np.flatnonzero(unsure)
            exact_beliefs = _LogBeliefs(self.log_likelihood, min(self.slots, again.size))
            t, a, e, _ = self._episodes(exact_beliefs, thr[again], off[again], policy, u[again])
            taps[again], active[again], track[again] = t, a, e
        return ContourBatch(taps, active, track, unsure)

    def _compiled_world(self) -> tuple[Any, ...] | None:
        """The arrays of the world's look-up for the compiled loop; None unless it can take it.

        The compiled loop does :class:`~activetouch.tasks.contour.ContourWorld`'s
        and :class:`~activetouch.tasks.replay.ReplayWorld`'s look-up itself, so
        it runs only for those classes' own ``lookup``, ``state_of``,
        ``nearest_class`` and ``nearest`` (a subclass that overrides one takes
        the loop that calls it).
        """
        from activetouch.tasks.contour import ContourWorld as Concrete

        world = self.world
        if not isinstance(world, Concrete) or not isinstance(world.replay, ReplayWorld):
            return None
        for cls, base, names in (
            (type(world), Concrete, ("lookup", "state_of", "nearest_class")),
            (type(world.replay), ReplayWorld, ("lookup", "nearest")),
        ):
            if any(getattr(cls, name) is not getattr(base, name) for name in names):
                return None
        return (
            np.array([world.radius, world.edge_position]),
            np.ascontiguousarray(world.replay.classes, dtype=float),
            bool(world._neighbours_suffice),
            *world.replay.lookup_tables(),
        )

    def _compiled_episodes(
        self,
        world: tuple[Any, ...],
        thr: np.ndarray,
        off: np.ndarray,
        policy: ContourPolicy,
        u: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_episodes` with the fast arithmetic, every step but NumPy's trigonometry compiled.

        ``world`` is :meth:`_compiled_world`'s tuple.

        Per step, over the slots still running: ``cos`` and ``sin`` of the
        moves (NumPy), the moves (:func:`~activetouch.tasks.kernels.contour.move_slots`),
        ``arctan2`` and ``hypot`` of the positions (NumPy, as
        :meth:`ContourWorld.state_of` calls them), then everything else in
        :func:`~activetouch.tasks.kernels.contour.contour_step`: the same
        operations in the same order as :meth:`_episodes` with
        :class:`_CompiledBeliefs`, so the same episodes bit for bit.
        """
        from activetouch.beliefs.kernels import pairwise_plan
        from activetouch.tasks.kernels import contour as kernel

        n = thr.size
        taps, active, track, unsure = _outcome_arrays(n)
        if n == 0:
            return taps, active, track, unsure
        table = np.ascontiguousarray(self.probabilities)
        u = np.ascontiguousarray(u, dtype=float)
        start = np.ascontiguousarray(self.world.start_positions(u[:, :2]), dtype=float)
        concrete: Any = self.world  # a ContourWorld (_compiled_world checked it)
        centre = np.ascontiguousarray(concrete.centre, dtype=np.float64)
        m = min(self.slots, n)
        slots_i = np.zeros((m, 5), dtype=np.intp)  # episode, taps, sequence, iteration, ends
        slots_i[:, 0] = np.arange(m)
        xy = start[:m].copy()
        normal = np.full(m, -np.pi / 2)  # ContourFollower.reset
        moving = np.zeros(m, dtype=bool)
        angle, length = np.zeros(m), np.zeros(m)
        p = np.ones((m, len(self.where), len(self.what)))
        offset, total = np.zeros(m, dtype=np.intp), np.ones(m)
        d = np.empty((m, 2))
        upcoming = np.array([m], dtype=np.intp)
        policy_f = np.array([policy.focal_point, policy.step, self.where.spacing], dtype=float)
        policy_i = np.array(
            [policy.iterations, policy.max_corrections, policy.max_taps], dtype=np.intp
        )
        plan = pairwise_plan(len(self.where))
        where_values = np.ascontiguousarray(self.where.values, dtype=float)
        what_values = np.ascontiguousarray(self.what.values, dtype=float)
        thr, off = np.ascontiguousarray(thr), np.ascontiguousarray(off)
        step: Any = kernel.contour_step  # a numba dispatcher: mypy cannot see its arguments
        while m:
            turn = angle[:m]
            kernel.move_slots(m, xy, moving, length, np.cos(turn), np.sin(turn), centre, d)
            dm = d[:m]
            polar, hyp = np.arctan2(dm[:, 1], dm[:, 0]), np.hypot(dm[:, 0], dm[:, 1])
            m = step(
                m, polar, hyp, slots_i, xy, normal, moving, angle, length, p, offset, total,
                *world, table, plan, where_values, what_values, policy_f, policy_i,
                thr, off, u, start, upcoming, taps, active, track, unsure, SLACK,
            )  # fmt: skip
        return taps, active, track, unsure

    def _episodes(
        self,
        beliefs: _Beliefs,
        thr: np.ndarray,
        off: np.ndarray,
        policy: ContourPolicy,
        u: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(taps, active length, tracking error, unsure)`` of every episode.

        The generic loop's steps for every slot at once: tap, update, the
        follower's decision (ContourFollower.decide), its move, restart or
        shift; a finished episode's slot takes the next one.
        """
        n = thr.size
        taps, active, track, unsure = _outcome_arrays(n)
        if n == 0:
            return taps, active, track, unsure
        world, focal, step = self.world, policy.focal_point, policy.step
        where, what, spacing = self.where.values, self.what.values, self.where.spacing
        start = world.start_positions(u[:, :2])
        w = min(beliefs.slots, n)
        episode = np.arange(w)
        xy = start[:w].copy()
        tapped = np.zeros(w, dtype=np.intp)  # taps so far
        sequence = np.zeros(w, dtype=np.intp)  # taps of the current correction sequence
        iteration = np.zeros(w, dtype=np.intp)
        ends = np.zeros(w, dtype=np.intp)  # correction sequences ended so far
        normal = np.full(w, -np.pi / 2)  # ContourFollower.reset
        upcoming = w
        while episode.size:
            m = episode.size
            beliefs.update(world.lookup(xy, u[episode, 2 + tapped]))
            tapped += 1
            p_where, p_what, tie_where, tie_what = beliefs.marginals()
            best_where, best_what = np.argmax(p_where, axis=1), np.argmax(p_what, axis=1)
            p_best = p_what[np.arange(m), best_what]
            est_where, est_what = where[best_where], what[best_what]
            t = thr[episode]
            sequence += 1
            limit = sequence == policy.max_corrections
            end = (p_best >= t) | limit
            final = end & (iteration == policy.iterations)
            forced = ~end & (tapped >= policy.max_taps)  # run_episode's step limit
            ended = end | forced  # a correction sequence ends at this tap
            scored = ended & (ends > 0)  # E_track skips the initial sequence
            predict = end & ~final
            correct = ~ended
            first = correct & (iteration == 0)
            doubt = (~limit & (np.abs(p_best - t) <= SLACK)) | (tie_what & (predict | first))
            doubt |= tie_where & (correct | scored)
            if doubt.any():
                unsure[episode[doubt]] = True
            if scored.any():
                track[episode[scored]] += np.abs(est_where[scored] - focal)
            ends += ended
            if predict.any():
                i = np.flatnonzero(predict)
                iteration[i] += 1
                sequence[i] = 0
                direction = np.radians(est_what[i] + off[episode[i]])
                normal[i] = direction - np.pi / 2
                xy[i, 0] += step * np.cos(direction)
                xy[i, 1] += step * np.sin(direction)
                beliefs.restart(i)
            if correct.any():
                i = np.flatnonzero(correct)
                f = i[iteration[i] == 0]
                normal[f] = np.radians(est_what[f]) - np.pi / 2
                delta = focal - est_where[i]
                xy[i, 0] += delta * np.cos(normal[i])
                xy[i, 1] += delta * np.sin(normal[i])
                active[episode[i]] += np.abs(delta)
                cells = np.rint(delta / spacing)
                moved = cells != 0
                if moved.any():
                    beliefs.shift(i[moved], cells[moved].astype(np.intp))
            done = np.flatnonzero(final | forced)
            if not done.size:
                continue
            taps[episode[done]] = tapped[done]
            fresh = min(done.size, n - upcoming)
            if fresh:
                slot = done[:fresh]
                new = np.arange(upcoming, upcoming + fresh)
                upcoming += fresh
                episode[slot], xy[slot] = new, start[new]
                for a in (tapped, sequence, iteration, ends):
                    a[slot] = 0
                normal[slot] = -np.pi / 2
                beliefs.restart(slot)
            if fresh < done.size:
                # no more episodes to start: drop the finished slots
                keep = np.ones(m, dtype=bool)
                keep[done[fresh:]] = False
                episode, xy, normal = episode[keep], xy[keep], normal[keep]
                tapped, sequence = tapped[keep], sequence[keep]
                iteration, ends = iteration[keep], ends[keep]
                beliefs.keep(keep)
        return taps, active, track, unsure


SLACK = 1e-9
"""Bound on the difference between the fast and the generic loop's normalised marginals
(both within about 1e-12 of the exact posterior): a marginal further than this from the
threshold and from its runner-up gives both the same decision."""

_SPAN_LIMIT = 600.0
"""Nats a correction sequence's belief may span (its widest likelihood row times its taps,
plus the log of the cells) before the fast path's probabilities, rescaled below a total of
1e-20 (46 nats), could leave the normal range of a double (708 nats below 1)."""


class _Beliefs:
    """The beliefs of the episodes in the engine's slots (one array row per slot)."""

    slots: int

    def update(self, taps: np.ndarray) -> None:
        """Absorb recorded tap ``taps[s]`` in slot ``s``'s belief."""
        raise NotImplementedError

    def marginals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Normalised "where" and "what" marginals, and which have a near-tie at the top."""
        raise NotImplementedError

    def restart(self, slots: np.ndarray) -> None:
        """Reset these slots' beliefs to the uniform prior."""
        raise NotImplementedError

    def shift(self, slots: np.ndarray, cells: np.ndarray) -> None:
        """Shift these slots' beliefs by whole "where" cells (non-zero), uniform fill."""
        raise NotImplementedError

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the slots where ``mask`` is true, in order."""
        raise NotImplementedError


class _LogBeliefs(_Beliefs):
    """GridBelief's arithmetic: log probabilities, renormalised by log-sum-exp after every
    update and shift, marginals from ``exp(log - max)``, every reduction in its order."""

    def __init__(self, table: np.ndarray, slots: int) -> None:
        self.table, self.slots = table, slots
        self.fill = -np.log(table.shape[1] * table.shape[2])
        self.log = np.full((slots, *table.shape[1:]), self.fill)
        self.no_ties = np.zeros(slots, dtype=bool)

    def update(self, taps: np.ndarray) -> None:
        self.log += self.table[taps]
        self.log = _normalised(self.log)

    def marginals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        top = self.log.max(axis=(1, 2))
        p = np.exp(self.log - top[:, None, None])
        where, what = p.sum(axis=2), p.sum(axis=1)
        where /= where.sum(axis=1, keepdims=True)
        what /= what.sum(axis=1, keepdims=True)
        ties = self.no_ties[: where.shape[0]]
        return where, what, ties, ties

    def restart(self, slots: np.ndarray) -> None:
        self.log[slots] = self.fill

    def shift(self, slots: np.ndarray, cells: np.ndarray) -> None:
        n = self.log.shape[1]
        padded = np.full((slots.size, 3 * n, self.log.shape[2]), self.fill)
        padded[:, n : 2 * n] = self.log[slots]
        start = n - np.clip(cells, -n, n)
        rows = start[:, None] + np.arange(n)
        self.log[slots] = _normalised(padded[np.arange(slots.size)[:, None], rows])

    def keep(self, mask: np.ndarray) -> None:
        self.log = self.log[mask]


def _normalised(log: np.ndarray) -> np.ndarray:
    """``log - logsumexp(log)`` per row, as GridBelief._normalise computes it."""
    top = log.max(axis=(1, 2))
    z = top + np.log(np.exp(log - top[:, None, None]).sum(axis=(1, 2)))
    log -= z[:, None, None]
    return log


class _ProbabilityBeliefs(_Beliefs):
    """Probabilities, multiplied by likelihood rows: no exponential per tap, no copy per shift.

    Slot ``s`` keeps grid cell ``g`` of its belief at row ``(g + offset[s]) mod n``
    of its array (cyclic along "where"): a shift changes the offset and
    overwrites only the cells it brings in, with the uniform prior's mass
    (``total / cells``, the belief being unnormalised), and an update
    multiplies every row by its cell's likelihood row, read from the table
    stored twice over so that any rotation is one window of it. Marginals
    come from matrix products (any summation order: they are screened with
    :data:`SLACK`). A belief is rescaled only when its total falls below
    1e-20; since a correction sequence spans less than :data:`_SPAN_LIMIT`
    nats (every likelihood row lies in ``[exp(-span), 1]``), every cell then
    stays inside a double's normal range.
    """

    def __init__(self, table: np.ndarray, slots: int) -> None:
        self.slots = slots
        n_where, n_what = table.shape[1:]
        self.size = n_where * n_what
        doubled = np.concatenate([table, table], axis=1)
        # windows[t, k] = rows k, k + 1, ... (mod n) of tap t's likelihood
        self.windows = np.lib.stride_tricks.sliding_window_view(doubled, n_where, axis=1).transpose(
            0, 1, 3, 2
        )
        self.p = np.ones((slots, n_where, n_what))
        self.offset = np.zeros(slots, dtype=np.intp)
        self.cells = np.arange(n_where)
        self.ones_where, self.ones_what = np.ones(n_where), np.ones(n_what)

    def update(self, taps: np.ndarray) -> None:
        # stored row f holds grid cell (f - offset) mod n
        self.p *= self.windows[taps, -self.offset % self.p.shape[1]]

    def marginals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        m, n_where, n_what = self.p.shape
        stored = (self.p.reshape(-1, n_what) @ self.ones_what).reshape(m, n_where)
        where = stored[np.arange(m)[:, None], (self.cells + self.offset[:, None]) % n_where]
        what = self.p.transpose(0, 2, 1) @ self.ones_where
        self.total = where.sum(axis=1)
        inverse = 1.0 / self.total
        where *= inverse[:, None]
        what *= inverse[:, None]
        small = np.flatnonzero(self.total < 1e-20)
        if small.size:
            self.p[small] *= inverse[small, None, None]
            self.total[small] = 1.0
        return where, what, _near_tie(where), _near_tie(what)

    def restart(self, slots: np.ndarray) -> None:
        self.p[slots] = 1.0
        self.offset[slots] = 0

    def shift(self, slots: np.ndarray, cells: np.ndarray) -> None:
        n = self.p.shape[1]
        offset = (self.offset[slots] - cells) % n
        self.offset[slots] = offset
        # the cells that come in: 0..c-1 for a shift by c > 0, n-1 down to n+c for c < 0
        count = np.minimum(np.abs(cells), n)
        each = np.repeat(np.arange(slots.size), count)
        within = np.arange(each.size) - np.repeat(np.cumsum(count) - count, count)
        grid = np.where(cells[each] > 0, within, n - 1 - within)
        fill = self.total[slots] / self.size
        self.p[slots[each], (grid + offset[each]) % n] = fill[each, None]

    def keep(self, mask: np.ndarray) -> None:
        self.p, self.offset = self.p[mask], self.offset[mask]


class _CompiledBeliefs(_ProbabilityBeliefs):
    """:class:`_ProbabilityBeliefs` with the update and marginals in one compiled pass.

    :func:`~activetouch.tasks.kernels.contour.update_contour_beliefs` (numba)
    multiplies each belief by its likelihood row and sums both marginals in
    the same pass, in a fixed order (the numpy path's matrix products leave
    it to the BLAS); both are screened with :data:`SLACK`, so the episodes'
    returns are the same.
    """

    def __init__(self, table: np.ndarray, slots: int) -> None:
        from activetouch.beliefs.kernels import pairwise_plan

        super().__init__(table, slots)
        self.table = np.ascontiguousarray(table)
        self.plan = pairwise_plan(table.shape[1])
        self.seen: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def update(self, taps: np.ndarray) -> None:
        from activetouch.tasks.kernels.contour import update_contour_beliefs

        m, n_where, n_what = self.p.shape
        where, what = np.empty((m, n_where)), np.empty((m, n_what))
        tie_where, tie_what = np.empty(m, dtype=bool), np.empty(m, dtype=bool)
        self.total = np.empty(m)
        update_contour_beliefs(
            self.p,
            self.table,
            np.ascontiguousarray(taps, dtype=np.intp),
            self.offset,
            self.plan,
            where,
            what,
            self.total,
            tie_where,
            tie_what,
            SLACK,
        )
        self.seen = (where, what, tie_where, tie_what)

    def marginals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self.seen is None:
            raise RuntimeError("marginals() before the first update()")
        return self.seen


def _near_tie(p: np.ndarray) -> np.ndarray:
    """Rows whose largest entry is within :data:`SLACK` of another."""
    top = p.max(axis=1)
    return (p >= (top - SLACK)[:, None]).sum(axis=1) > 1
