"""Many active focal episodes at once: histogram filter + replay world, compiled or vectorised."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs import GridAxis
from activetouch.policies import check_threshold
from activetouch.tasks.replay import ReplayWorld


@dataclass(frozen=True)
class EpisodeDraws:
    """Everything random about a batch of replayed episodes, drawn up front.

    Attributes
    ----------
    classes : ndarray of int, shape (n,)
        True class of each episode (index into the world's classes).
    starts : ndarray, shape (n,)
        True start position of each episode, mm.
    uniforms : ndarray, shape (n, max_steps)
        Uniform draws that pick among repeated recordings at each tap.
    """

    classes: np.ndarray
    starts: np.ndarray
    uniforms: np.ndarray

    @classmethod
    def sample(
        cls, world: ReplayWorld, n: int, max_steps: int, rng: np.random.Generator
    ) -> EpisodeDraws:
        """Draws of ``n`` episodes from one generator."""
        k = rng.integers(world.classes.size, size=n)
        x = world.positions[rng.integers(world.positions.size, size=n)]
        return cls(k, x, rng.random((n, max_steps)))

    @classmethod
    def per_episode(
        cls, world: ReplayWorld, generators: list[np.random.Generator], max_steps: int
    ) -> EpisodeDraws:
        """One episode's draws from each generator, the same as ``sample(world, 1, ...)``."""
        return cls.concatenate([cls.sample(world, 1, max_steps, g) for g in generators])

    @classmethod
    def concatenate(cls, parts: list[EpisodeDraws]) -> EpisodeDraws:
        """The draws of several batches, one after the other."""
        return cls(
            np.concatenate([p.classes for p in parts]),
            np.concatenate([p.starts for p in parts]),
            np.concatenate([p.uniforms for p in parts]),
        )

    def check(self, world: ReplayWorld, n: int, max_steps: int) -> None:
        """Raise ``ValueError`` unless these are draws of ``n`` episodes for ``world``."""
        if self.classes.shape != (n,) or self.starts.shape != (n,):
            raise ValueError(f"draws are for {self.classes.shape[0]} episodes, not {n}")
        if self.uniforms.shape != (n, max_steps):
            raise ValueError(f"uniforms must have shape ({n}, {max_steps})")
        if self.classes.min() < 0 or self.classes.max() >= world.classes.size:
            raise ValueError("draw classes must index the world's classes")


@dataclass(frozen=True)
class FocalBatch:
    """Outcome of a batch of active focal episodes (one entry per episode).

    Attributes
    ----------
    taps : ndarray of int
        Decision time ``T``.
    correct : ndarray of bool
        Whether the decided class is the true one.
    decision : ndarray of float
        The decided "what" value.
    truth : ndarray of float
        The true "what" value.
    start : ndarray of float
        The true starting position, mm.
    probability : ndarray of float, shape (n, max_steps), optional
        With ``record=True``: the marginal probability of the MAP "what"
        class after every tap (NaN after the decision).
    estimate : ndarray of float, shape (n, max_steps), optional
        With ``record=True``: that MAP class's "what" value after every tap
        (NaN after the decision).
    """

    taps: np.ndarray
    correct: np.ndarray
    decision: np.ndarray
    truth: np.ndarray
    start: np.ndarray
    probability: np.ndarray | None = None
    estimate: np.ndarray | None = None

    def returns(self, c: float) -> np.ndarray:
        """Negative Bayes risk ``-(c T + e)`` of every episode."""
        from activetouch.tasks.reward import bayes_risk_return

        return np.asarray(bayes_risk_return(self.taps, self.correct, c))


class FocalEngine:
    """Many active focal episodes at once: a histogram filter on a replay world, vectorised.

    This is the loop of :func:`~activetouch.tasks.run_episode` with a
    :class:`~activetouch.estimators.HistogramFilter` (deterministic shift,
    uniform fill of the cells shifted in), an
    :class:`~activetouch.policies.ActiveFocal` policy moving in whole cells
    (``resolution`` = the cell spacing) and a
    :class:`~activetouch.tasks.replay.ReplayWorld`, run by a compiled kernel
    (:mod:`activetouch.tasks.kernels.focal`, numba, compiled on first use
    and cached) that takes the episodes one after another; the same
    episodes, bit for bit, as array operations over episodes in numpy
    (``run(reference=True)``). Beliefs are kept as probabilities renormalised
    after every step (the tempered likelihoods of the tasks cannot
    underflow a 64-bit float in the few dozen steps of an episode).

    Parameters
    ----------
    world : ReplayWorld
        The recorded test taps; its classes must equal ``what.values``.
    likelihood : ndarray, shape (n_taps, len(where) * len(what))
        Log-likelihood of every recorded tap under every grid cell
        (``where`` major, as :class:`~activetouch.beliefs.GridBelief` lays out
        a (where, what) grid). Converted once to probabilities.
    where, what : GridAxis
        The grid of the histogram filter.
    """

    def __init__(
        self, world: ReplayWorld, likelihood: np.ndarray, where: GridAxis, what: GridAxis
    ) -> None:
        if not np.array_equal(world.classes, what.values):
            raise ValueError("the world's classes differ from the grid's 'what' axis")
        table = np.asarray(likelihood, dtype=float)
        if table.shape != (world.features.shape[0], len(where) * len(what)):
            raise ValueError(
                f"likelihood table has shape {table.shape}; expected "
                f"({world.features.shape[0]}, {len(where) * len(what)})"
            )
        self.world, self.where, self.what = world, where, what
        # each row scaled so its largest entry is 1: the belief update is then a product
        self.probabilities = np.exp(table - table.max(axis=1, keepdims=True)).reshape(
            -1, len(where), len(what)
        )

    def run(
        self,
        thresholds: ArrayLike,
        focal_points: ArrayLike,
        rng: np.random.Generator | None = None,
        max_steps: int = 50,
        workers: int = 1,
        draws: EpisodeDraws | None = None,
        reference: bool = False,
        record: bool = False,
    ) -> FocalBatch:
        """One episode per (threshold, focal point) pair, many at a time.

        Parameters
        ----------
        thresholds, focal_points : array_like, shape (n,)
            Policy parameters per episode (broadcast together).
        rng : numpy.random.Generator, optional
            Draws every episode's :class:`EpisodeDraws` (unless ``draws`` is given).
        max_steps : int
            Decision forced at this many taps.
        workers : int
            Threads to split the episodes over (the kernel and numpy release
            the GIL). The results do not depend on it: all randomness is
            drawn beforehand.
        draws : EpisodeDraws, optional
            The episodes' random draws, e.g. from one generator per episode
            (as the search layer hands out) or fixed starts for common random
            numbers.
        reference : bool
            Run the previous implementation (numpy array operations over
            slots of episodes) instead of the compiled kernel
            (:func:`~activetouch.tasks.kernels.focal.run_focal_episodes`),
            kept to check and time the kernel against; the results are the
            same bit for bit.
        record : bool
            Also return each episode's agent state after every tap (the MAP
            class and its probability, :attr:`FocalBatch.probability` and
            :attr:`FocalBatch.estimate`); the episodes are the same.
        """
        thr, foc = np.broadcast_arrays(
            np.asarray(thresholds, dtype=float), np.asarray(focal_points, dtype=float)
        )
        thr, foc = thr.ravel(), foc.ravel()
        bad = ~((thr > 0.0) & (thr <= 1.0))
        if bad.any():
            check_threshold(thr[bad][0])
        if not np.all(np.isfinite(foc)):
            raise ValueError("focal points must be finite")
        n = thr.size
        if draws is None:
            if rng is None:
                raise ValueError("give either rng or draws")
            draws = EpisodeDraws.sample(self.world, n, max_steps, rng)
        draws.check(self.world, n, max_steps)
        k, x0, u = draws.classes, draws.starts, draws.uniforms
        chunks = np.array_split(np.arange(n), max(workers, 1))
        lik, world, where = self.probabilities, self.world, self.where
        args = [(world, lik, where, thr[c], foc[c], k[c], x0[c], u[c], max_steps) for c in chunks]
        engine = partial(_run_streamed if reference else _run_compiled, record=record)
        if workers > 1:
            with ThreadPoolExecutor(workers) as pool:
                parts = list(pool.map(lambda a: engine(*a), args))
        else:
            parts = [engine(*args[0])]
        taps = np.concatenate([p[0] for p in parts])
        decided = np.concatenate([p[1] for p in parts])
        truth = self.what.values[k]
        decision = self.what.values[decided]
        if not record:
            return FocalBatch(taps, decision == truth, decision, truth, x0)
        probability = np.concatenate([p[2] for p in parts])
        index = np.concatenate([p[3] for p in parts])
        estimate = np.where(index >= 0, self.what.values[np.maximum(index, 0)], np.nan)
        return FocalBatch(taps, decision == truth, decision, truth, x0, probability, estimate)


def _run_compiled(world, lik, where, thr, foc, k, x0, u, max_steps, record=False):
    """The episodes one at a time in the compiled kernel; :func:`_run_streamed`'s results."""
    from activetouch.beliefs.kernels import pairwise_plan
    from activetouch.tasks.kernels.focal import run_focal_episodes

    n = thr.size
    taps = np.zeros(n, dtype=np.intp)
    decided = np.zeros(n, dtype=np.intp)
    shape = (n, max_steps) if record else (0, 0)
    seen_p = np.full(shape, np.nan)
    seen_k = np.full(shape, -1, dtype=np.intp)
    run_focal_episodes(
        np.ascontiguousarray(lik.reshape(lik.shape[0], -1)),
        *world.lookup_tables(),
        pairwise_plan(lik.shape[1] * lik.shape[2]),
        np.ascontiguousarray(where.values, dtype=float),
        float(where.spacing),
        np.ascontiguousarray(thr, dtype=float),
        np.ascontiguousarray(foc, dtype=float),
        np.ascontiguousarray(k, dtype=np.intp),
        np.ascontiguousarray(x0, dtype=float),
        np.ascontiguousarray(u, dtype=float),
        int(max_steps),
        taps,
        decided,
        seen_p,
        seen_k,
    )
    return (taps, decided, seen_p, seen_k) if record else (taps, decided)


def _run_streamed(world, lik, where, thr, foc, k, x0, u, max_steps, slots=512, record=False):
    """Episodes streamed through a fixed set of slots: a finished episode's slot takes the next.

    Every operation is per episode (row), so each episode sees the same
    arithmetic in the same order whatever else shares the array (the earlier
    engine of lockstep blocks gave the same episodes bit for bit); buffers
    preallocated for the slots spare the allocator a multi-megabyte
    temporary per step. The numpy reference of :func:`_run_compiled`. With ``record`` it also
    returns every step's MAP class and its probability, from the exact
    marginal the decision reads.
    """
    n = thr.size
    taps = np.zeros(n, dtype=np.intp)
    decided = np.zeros(n, dtype=np.intp)
    seen_p = np.full((n, max_steps), np.nan) if record else None
    seen_k = np.full((n, max_steps), -1, dtype=np.intp) if record else None
    if n == 0:
        return (taps, decided, seen_p, seen_k) if record else (taps, decided)
    n_where, n_what = lik.shape[1], lik.shape[2]
    fill = 1.0 / (n_where * n_what)
    spacing, centres = where.spacing, where.values
    w = min(slots, n)
    episode = np.arange(w)  # the episode in each slot
    step = np.ones(w, dtype=np.intp)  # the tap each slot takes next, from 1
    x = x0[:w].copy()
    belief = np.full((w, n_where, n_what), fill)
    rows = np.empty_like(belief)
    # the borders keep the prior mass; only the middle is ever written
    padded = np.full((w, 3 * n_where, n_what), fill)
    windows = np.lib.stride_tricks.sliding_window_view(padded, n_where, axis=1).transpose(
        0, 1, 3, 2
    )
    upcoming = w  # the next episode to start
    ones = np.ones(n_where)
    while episode.size:
        m = episode.size
        rows_m = rows[:m]
        taken = world.lookup(k[episode], x, u[episode, step - 1])
        np.take(lik, taken, axis=0, out=rows_m, mode="clip")  # valid indices: no buffering
        belief *= rows_m
        belief /= belief.sum(axis=(1, 2), keepdims=True)
        # the "what" marginal in any summation order (a matrix product) rules out most
        # decisions; the exact one, in the reference's order, decides the rest
        near = np.matmul(belief.transpose(0, 2, 1), ones).max(axis=1) >= thr[episode] - _SLACK
        if record:
            near[:] = True  # every step's exact marginal is recorded
        candidates = np.flatnonzero(near | (step == max_steps))
        p_what = belief[candidates].sum(axis=1)
        best = np.argmax(p_what, axis=1)
        p_best = p_what[np.arange(candidates.size), best]
        decide = (p_best >= thr[episode[candidates]]) | (step[candidates] == max_steps)
        if record:
            seen_p[episode, step - 1] = p_best
            seen_k[episode, step - 1] = best
        done = np.zeros(m, dtype=bool)
        done[candidates[decide]] = True
        taps[episode[candidates[decide]]] = step[candidates[decide]]
        decided[episode[candidates[decide]]] = best[decide]
        moving = np.flatnonzero(~done)
        if moving.size:
            mv = episode[moving]
            estimate = centres[_where_argmax(belief)[moving]]
            # moves in whole cells, like ActiveFocal(resolution=spacing)
            cells = np.rint((foc[mv] - estimate) / spacing)
            x[moving] = world.clip(x[moving] + spacing * cells)
            shift = np.clip(cells.astype(np.intp), -n_where, n_where)
            # shift only the beliefs that move: copy them between borders of the uniform
            # prior mass and cut out each window; the next update renormalises
            sel = shift != 0
            if sel.any():
                which = moving[sel]
                inner = padded[: which.size]
                inner[:, n_where : 2 * n_where] = belief[which]
                belief[which] = windows[np.arange(which.size), n_where - shift[sel]]
            step[moving] += 1
        finished = np.flatnonzero(done)
        fresh = min(finished.size, n - upcoming)
        if fresh:
            slot = finished[:fresh]
            new = np.arange(upcoming, upcoming + fresh)
            upcoming += fresh
            episode[slot], step[slot], x[slot] = new, 1, x0[new]
            belief[slot] = fill
        if fresh < finished.size:
            # no more episodes to start: drop the finished slots
            keep = np.ones(m, dtype=bool)
            keep[finished[fresh:]] = False
            episode, step, x, belief = episode[keep], step[keep], x[keep], belief[keep]
    return (taps, decided, seen_p, seen_k) if record else (taps, decided)


_SLACK = 1e-9
"""Bound on the difference between two summation orders of a marginal of a normalised belief
(at most ``cells * eps`` of 1, about 1e-13): an approximate marginal further than this from a
threshold or from the runner-up decides the same as the exact one."""


def _where_argmax(belief):
    """``argmax(belief.sum(axis=2), axis=1)``, the marginal summed as a matrix product.

    Rows whose largest "where" marginal is within :data:`_SLACK` of another
    are summed again by numpy as the reference does, so ties break alike.
    """
    marginal = np.matmul(belief, np.ones(belief.shape[2]))
    top = np.argmax(marginal, axis=1)
    peak = marginal[np.arange(top.size), top]
    close = np.flatnonzero((marginal >= (peak - _SLACK)[:, None]).sum(axis=1) > 1)
    if close.size:
        top[close] = np.argmax(belief[close].sum(axis=2), axis=1)
    return top
