"""Counterfactual outcomes of a threshold rule: taps and correctness at every threshold.

A :class:`~activetouch.policies.ThresholdPolicy` decides at the first tap
whose MAP "what" probability reaches its threshold (or when ``max_steps``
forces it). If its *moves* do not depend on the threshold (the family
declares ``threshold_index``, see
:class:`~activetouch.policies.family.PolicyFamily`; true
of ActiveFocal and the passive policies, not of a policy that moves
differently near its threshold), the episode run with threshold ``t`` is,
tap for tap, the episode of every lower threshold ``t' <= t`` up to the
tap where ``t'`` is first reached. So one recorded episode gives the
outcome ``(taps, correct)`` at every ``t' <= t`` at no extra taps: a
*censored curve*, complete up to ``t`` (and beyond, wherever the final
tap's probability already exceeds ``t'``, or everywhere if the decision was
forced at ``max_steps``).

Only the *record* taps matter: those whose probability exceeds every
earlier tap's (the first tap at which any threshold is reached is one of
them), so :class:`ThresholdCurves` keeps just those, a few per episode.

Examples
--------
>>> p = np.array([[0.3, 0.25, 0.7, np.nan]])   # MAP probability after each tap
>>> ok = np.array([[False, True, True, False]])  # whether that MAP class is the true one
>>> curves = ThresholdCurves.from_trajectories(p, ok, taps=[3], max_steps=4)
>>> taps, correct, seen = curves.outcomes([0.2, 0.5, 0.7, 0.9])
>>> taps.tolist(), correct.tolist(), seen.tolist()
([[1, 3, 3, 0]], [[False, True, True, False]], [[True, True, True, False]])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.policies.family import PolicyFamily
from activetouch.tasks.episode import Episode
from activetouch.tasks.focal_batch import FocalBatch
from activetouch.tasks.reward import bayes_risk_return

_PAD = 2.0
"""Probability of the padding records: above every threshold, told apart by a step of 0."""


def check_threshold_independent(family: PolicyFamily) -> int:
    """The index of ``family``'s threshold, or raise unless its moves do not depend on it.

    Counterfactual outcomes are only valid for such a family (see the module
    docstring); a family declares it with ``threshold_index``.

    Examples
    --------
    >>> from activetouch.policies import ActiveFocalFamily
    >>> check_threshold_independent(ActiveFocalFamily((0.01, 0.999), (-40.0, 0.0)))
    0
    """
    index = getattr(family, "threshold_index", None)
    if index is None:
        raise ValueError(
            f"{type(family).__name__} declares no threshold_index (a decision threshold its "
            "moves do not depend on): counterfactual threshold outcomes would be wrong for it"
        )
    return int(index)


@dataclass(frozen=True)
class ThresholdCurves:
    """The record taps of ``n`` episodes, from which their outcome at any threshold follows.

    Attributes
    ----------
    probability : ndarray, shape (n, r)
        MAP "what" probability at each record tap, increasing along a row
        (padding: 2.0).
    step : ndarray of int, shape (n, r)
        The tap (from 1) of each record (padding: 0).
    correct : ndarray of bool, shape (n, r)
        Whether the MAP class at that tap is the true one.
    taps : ndarray of int, shape (n,)
        Taps the episode actually ran.
    forced : ndarray of bool, shape (n,)
        Whether it ran to ``max_steps`` without deciding (then it is
        complete: every threshold it never reached decides at ``max_steps``
        with its last MAP class).
    forced_correct : ndarray of bool, shape (n,)
        Correctness of the last tap's MAP class.
    max_steps : int
        The step limit the episodes ran under.
    """

    probability: np.ndarray
    step: np.ndarray
    correct: np.ndarray
    taps: np.ndarray
    forced: np.ndarray
    forced_correct: np.ndarray
    max_steps: int

    @property
    def n(self) -> int:
        """Number of episodes."""
        return int(self.taps.size)

    @property
    def highest(self) -> np.ndarray:
        """The highest MAP probability each episode reached, shape (n,).

        An episode decides at every threshold up to it; a forced episode
        (:attr:`forced`) stalled just below it.
        """
        return np.where(self.step > 0, self.probability, -np.inf).max(axis=1)

    @classmethod
    def from_trajectories(
        cls,
        probability: ArrayLike,
        correct: ArrayLike,
        taps: ArrayLike,
        max_steps: int,
        forced: ArrayLike | None = None,
    ) -> ThresholdCurves:
        """Curves from per-tap trajectories (shape (n, s); entries after ``taps`` ignored).

        ``forced`` defaults to "ran ``max_steps`` taps"; give it when an
        episode may decide at exactly ``max_steps``.
        """
        p = np.atleast_2d(np.asarray(probability, dtype=float))
        ok = np.atleast_2d(np.asarray(correct, dtype=bool))
        t = np.asarray(taps, dtype=np.intp).reshape(-1)
        if p.shape != ok.shape or p.shape[0] != t.size:
            raise ValueError(
                f"trajectories of shape {p.shape} and {ok.shape} for {t.size} episodes"
            )
        if t.size and (t.min() < 1 or t.max() > min(p.shape[1], max_steps)):
            raise ValueError("taps must be between 1 and the trajectories' length (and max_steps)")
        alive = np.arange(p.shape[1])[None, :] < t[:, None]
        p = np.where(alive, p, -np.inf)
        best_before = np.concatenate(
            [np.full((p.shape[0], 1), -np.inf), np.maximum.accumulate(p, axis=1)[:, :-1]], axis=1
        )
        is_record = alive & (p > best_before)
        width = max(int(is_record.sum(axis=1).max(initial=0)), 1)
        prob = np.full((t.size, width), _PAD)
        step = np.zeros((t.size, width), dtype=np.intp)
        right = np.zeros((t.size, width), dtype=bool)
        rows, cols = np.nonzero(is_record)
        slot = np.cumsum(is_record, axis=1)[rows, cols] - 1
        prob[rows, slot], step[rows, slot], right[rows, slot] = (
            p[rows, cols],
            cols + 1,
            ok[rows, cols],
        )
        forced_ = t >= max_steps if forced is None else np.asarray(forced, dtype=bool).reshape(-1)
        last = ok[np.arange(t.size), t - 1] if t.size else np.zeros(0, dtype=bool)
        return cls(prob, step, right, t, forced_, last, int(max_steps))

    @classmethod
    def from_batch(
        cls, batch: FocalBatch, thresholds: ArrayLike, max_steps: int
    ) -> ThresholdCurves:
        """Curves of a batch run with ``record=True`` at ``thresholds`` (shape (n,) or scalar)."""
        if batch.probability is None or batch.estimate is None:
            raise ValueError("the batch has no trajectories: run the engine with record=True")
        right = batch.estimate == batch.truth[:, None]
        thr = np.broadcast_to(np.asarray(thresholds, dtype=float), batch.taps.shape)
        last_p = batch.probability[np.arange(batch.taps.size), batch.taps - 1]
        forced = (batch.taps >= max_steps) & (last_p < thr)
        return cls.from_trajectories(batch.probability, right, batch.taps, max_steps, forced)

    @classmethod
    def from_episodes(
        cls, episodes: Sequence[Episode], thresholds: ArrayLike, max_steps: int
    ) -> ThresholdCurves:
        """Curves of episodes of the generic loop (:func:`~activetouch.tasks.run_episode`).

        ``thresholds`` are the ones the episodes ran with; each episode's
        ``what`` variable is the decided one.
        """
        if not episodes:
            raise ValueError("no episodes")
        width = max(e.taps for e in episodes)
        p = np.zeros((len(episodes), width))
        ok = np.zeros((len(episodes), width), dtype=bool)
        for i, e in enumerate(episodes):
            if e.what is None:
                raise ValueError("an episode without a decided variable has no curve")
            truth = e.true_states[-1][e.what]
            for s, state in enumerate(e.states):
                p[i, s] = state.probability[e.what]
                ok[i, s] = abs(state.estimate[e.what] - truth) < 1e-9
        taps = np.array([e.taps for e in episodes])
        thr = np.broadcast_to(np.asarray(thresholds, dtype=float), taps.shape)
        forced = np.array([e.decision.forced for e in episodes]) & (
            p[np.arange(taps.size), taps - 1] < thr
        )
        return cls.from_trajectories(p, ok, taps, max_steps, forced)

    @classmethod
    def concatenate(cls, parts: Sequence[ThresholdCurves]) -> ThresholdCurves:
        """The episodes of several curves, one after the other."""
        if not parts:
            raise ValueError("nothing to concatenate")
        if len({p.max_steps for p in parts}) > 1:
            raise ValueError("curves of different max_steps")
        width = max(p.probability.shape[1] for p in parts)

        def pad(a: np.ndarray, value: Any) -> np.ndarray:
            return np.pad(a, ((0, 0), (0, width - a.shape[1])), constant_values=value)

        return cls(
            np.concatenate([pad(p.probability, _PAD) for p in parts]),
            np.concatenate([pad(p.step, 0) for p in parts]),
            np.concatenate([pad(p.correct, False) for p in parts]),
            np.concatenate([p.taps for p in parts]),
            np.concatenate([p.forced for p in parts]),
            np.concatenate([p.forced_correct for p in parts]),
            parts[0].max_steps,
        )

    def outcomes(self, thresholds: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(taps, correct, observed)`` of every episode at every threshold, each (n, k).

        Where ``observed`` is false the episode stopped before it would
        have reached that threshold (its taps and correctness there are 0
        and false, and unknown).
        """
        t = np.asarray(thresholds, dtype=float).reshape(-1)
        reached = self.probability[:, None, :] >= t[None, :, None]  # (n, k, r)
        first = reached.argmax(axis=2)
        rows = np.arange(self.n)[:, None]
        hit = reached.any(axis=2) & (self.step[rows, first] > 0)
        step = np.where(hit, self.step[rows, first], 0)
        taps = np.where(hit, step, np.where(self.forced, self.max_steps, 0)[:, None])
        correct = np.where(
            hit, self.correct[rows, first], self.forced_correct[:, None] & self.forced[:, None]
        )
        return taps, correct, hit | self.forced[:, None]

    def returns(self, c: float, thresholds: ArrayLike) -> np.ndarray:
        """Return ``-(c T + e)`` of every episode at every threshold, (n, k); NaN if unobserved."""
        taps, correct, seen = self.outcomes(thresholds)
        return np.where(seen, bayes_risk_return(taps, correct, c), np.nan)

    def to_json(self) -> dict[str, Any]:
        """The curves as plain lists (for an optimiser's saved state)."""
        used = self.step > 0
        return {
            "records": [
                [
                    [int(s), float(p), bool(k)]
                    for s, p, k in zip(
                        self.step[i][m], self.probability[i][m], self.correct[i][m], strict=True
                    )
                ]
                for i, m in enumerate(used)
            ],
            "taps": self.taps.tolist(),
            "forced": self.forced.tolist(),
            "forced_correct": self.forced_correct.tolist(),
            "max_steps": self.max_steps,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ThresholdCurves:
        """Curves saved by :meth:`to_json`."""
        records = data["records"]
        n, width = len(records), max([len(r) for r in records] + [1])
        prob = np.full((n, width), _PAD)
        step = np.zeros((n, width), dtype=np.intp)
        right = np.zeros((n, width), dtype=bool)
        for i, rec in enumerate(records):
            for j, (s, p, k) in enumerate(rec):
                step[i, j], prob[i, j], right[i, j] = s, p, k
        return cls(
            prob,
            step,
            right,
            np.asarray(data["taps"], dtype=np.intp).reshape(-1),
            np.asarray(data["forced"], dtype=bool).reshape(-1),
            np.asarray(data["forced_correct"], dtype=bool).reshape(-1),
            int(data["max_steps"]),
        )


def episode_curves(
    task: Any, thetas: ArrayLike, rngs: Sequence[np.random.Generator]
) -> tuple[ThresholdCurves, np.ndarray]:
    """Run one episode of ``thetas[i]`` per ``rngs[i]`` and record its threshold curve.

    ``task`` is a :class:`~activetouch.tasks.perception.FocalPerceptionTask`
    whose family is threshold-independent (else ``ValueError``). On the
    vectorised engine the episodes are those of ``task.batch`` with the same
    generators; otherwise they run on the generic loop.

    Returns
    -------
    curves : ThresholdCurves
        One curve per episode.
    returns : ndarray, shape (n,)
        Each episode's own return, at its own threshold and the task's ``c``.
    """
    index = check_threshold_independent(task.family)
    t = task.check_thetas(thetas)
    if len(rngs) != len(t):
        raise ValueError(f"need one generator per candidate ({len(t)}), got {len(rngs)}")
    thresholds = t[:, index]
    if task.vectorised:
        from activetouch.tasks.focal_batch import EpisodeDraws

        draws = EpisodeDraws.per_episode(task.world, list(rngs), task.max_steps)
        thr, foc = task.family.engine_parameters(t)
        batch = task.engine.run(thr, foc, max_steps=task.max_steps, draws=draws, record=True)
        curves = ThresholdCurves.from_batch(batch, thresholds, task.max_steps)
        return curves, batch.returns(task.c)
    episodes = [task.episode(theta, rng) for theta, rng in zip(t, rngs, strict=True)]
    curves = ThresholdCurves.from_episodes(episodes, thresholds, task.max_steps)
    return curves, np.array([task.episode_return(e) for e in episodes])
