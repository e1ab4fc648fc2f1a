"""The learning loop: trials of ask -> evaluate (in parallel) -> tell, logged and resumable."""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from activetouch.search.optimiser import Optimiser, check_int
from activetouch.search.trial_log import TrialLog
from activetouch.threads import limited_threads, one_thread_in_workers


class Objective(Protocol):
    """A noisy black box to maximise: one episodic return per call.

    ``objective(theta, rng)`` gets the parameters, shape (d,), and the
    generator that is the only source of randomness of that episode. An
    objective may also define ``batch(thetas, rngs) -> (n, samples)``, with
    ``rngs[i][s]`` the generator of candidate ``i``, sample ``s``: the loop
    then makes one call per trial (per worker) instead of ``n * samples``.
    ``batch`` must give the numbers the scalar call would give with the same
    generators.
    """

    def __call__(self, theta: np.ndarray, rng: np.random.Generator) -> float: ...


def episode_rng(seed: int, trial: int, candidate: int, sample: int) -> np.random.Generator:
    """The generator of one episode: a pure function of (seed, trial, candidate, sample).

    Examples
    --------
    >>> a = episode_rng(0, 3, 1, 0).random()
    >>> a == episode_rng(0, 3, 1, 0).random(), a == episode_rng(0, 3, 1, 1).random()
    (True, False)
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(trial, candidate, sample)))


def evaluate(
    objective: Objective,
    thetas: np.ndarray,
    seed: int,
    trial: int,
    samples: int,
    first: int = 0,
) -> np.ndarray:
    """Returns of candidates ``first, first + 1, ...`` of a trial, shape (n, samples).

    Uses ``objective.batch`` when the objective has one, else one call per
    episode. This is the unit of work sent to an executor's workers.
    """
    one_thread_in_workers()
    thetas = np.array(thetas, dtype=float)
    rngs = [
        [episode_rng(seed, trial, first + i, s) for s in range(samples)] for i in range(len(thetas))
    ]
    batch = getattr(objective, "batch", None)
    if callable(batch):
        out = np.asarray(batch(thetas, rngs), dtype=float)
        if out.shape != (len(thetas), samples):
            raise ValueError(
                f"objective.batch returned shape {out.shape}, expected ({len(thetas)}, {samples})"
            )
        return out
    return np.array(
        [
            [float(objective(theta.copy(), g)) for g in row]
            for theta, row in zip(thetas, rngs, strict=True)
        ],
        dtype=float,
    ).reshape(len(thetas), samples)


@dataclass
class SearchResult:
    """The history of a search and its outcome.

    Attributes
    ----------
    thetas : ndarray, shape (m, d)
        Every candidate evaluated, in order (``m`` = total over trials).
    returns : ndarray, shape (m, samples)
        The return of each episode of each candidate.
    trial : ndarray of int, shape (m,)
        Trial index of each candidate.
    recommendations : ndarray, shape (trials, d)
        ``optimiser.recommend()`` after each trial.
    timing : ndarray, shape (trials, 3)
        Seconds spent in ask, evaluation and tell (+ recommend) per trial.
    recommendation : ndarray, shape (d,)
        The optimiser's final recommendation.
    optimiser : Optimiser
        The optimiser, in its final state.
    seed, samples : int
        The run's seed and episodes per candidate.
    """

    thetas: np.ndarray
    returns: np.ndarray
    trial: np.ndarray
    recommendations: np.ndarray
    timing: np.ndarray
    recommendation: np.ndarray
    optimiser: Optimiser
    seed: int
    samples: int

    @property
    def trials(self) -> int:
        """Number of trials run."""
        return len(self.recommendations)

    @property
    def mean_returns(self) -> np.ndarray:
        """Mean return of each candidate over its samples, shape (m,)."""
        return self.returns.mean(axis=1)

    def best(self) -> tuple[np.ndarray, float]:
        """The candidate with the highest mean return, and that return."""
        i = int(np.argmax(self.mean_returns))
        return self.thetas[i].copy(), float(self.mean_returns[i])


@limited_threads(1)  # reproducible whatever OPENBLAS_NUM_THREADS says, and fastest
def optimise(
    objective: Objective,
    optimiser: Optimiser,
    trials: int,
    samples: int = 1,
    executor: Executor | None = None,
    log: str | os.PathLike[str] | None = None,
    seed: int = 0,
    progress: bool = False,
    on_trial: Callable[[int], None] | None = None,
) -> SearchResult:
    """Run ``trials`` ask/tell trials of ``optimiser`` on ``objective``.

    Each trial asks for candidates, evaluates every candidate ``samples``
    times (the episodes of candidate ``i`` of trial ``t`` draw from
    :func:`episode_rng` ``(seed, t, i, s)``, so the numbers do not depend
    on where they are computed), tells the optimiser the mean return of each
    candidate and records the trial.

    Parameters
    ----------
    objective : callable
        ``objective(theta, rng) -> float``, optionally with ``batch`` (see :class:`Objective`).
    optimiser : Optimiser
        A freshly built optimiser (or one in the state the log started from).
    trials : int
        Total number of trials, including any already in ``log``.
    samples : int
        Episodes averaged per candidate.
    executor : concurrent.futures.Executor, optional
        Evaluates the candidates of each trial in parallel, split into one
        chunk per worker (e.g. a ``ProcessPoolExecutor``, or
        ``dask.distributed.Client(...).get_executor()``). The objective must
        then be picklable. Default: in this process.
    log : path, optional
        Append-only JSON-lines trial log. If it exists and was written by the
        same configuration (objective, optimiser, initial state, seed,
        samples), the run resumes after its last complete trial: the result
        equals an uninterrupted run's. A log of another configuration raises
        :class:`~activetouch.search.trial_log.TrialLogError`.
    seed : int
        Seed of the episodes' random streams (>= 0).
    progress : bool
        Show a progress bar (tqdm).
    on_trial : callable, optional
        ``on_trial(done)`` with the number of trials done: once after the log
        is read (trials resumed), then after every trial (for a caller's
        own progress display).

    Returns
    -------
    SearchResult

    Examples
    --------
    >>> from activetouch.search import XNES, benchmark
    >>> f = benchmark("paraboloid")
    >>> result = optimise(f, XNES(f.bounds, x0=[1.0, -1.0], rng=0), trials=100)
    >>> result.thetas.shape, bool(f.residual_error(result.recommendation) < 1e-3)
    ((600, 2), True)
    """
    trials = check_int(trials, "trials", 0)
    samples = check_int(samples, "samples", 1)
    seed = check_int(seed, "seed", 0)
    if not isinstance(optimiser, Optimiser):
        raise TypeError(f"optimiser must be an Optimiser, got {type(optimiser).__name__}")
    if not callable(objective):
        raise TypeError(f"objective must be callable, got {type(objective).__name__}")
    history: list[dict[str, Any]] = []
    trial_log = TrialLog(Path(log)) if log is not None else None
    bar = None
    try:
        if trial_log is not None:
            header = log_header(objective, optimiser, seed, samples)
            history = trial_log.open(header)[:trials]
            if history:
                optimiser.load_state_dict(history[-1]["state"])
        workers = _workers(executor) if executor is not None else 1
        bar = _progress(trials, len(history)) if progress else None
        if on_trial is not None:
            on_trial(len(history))
        for t in range(len(history), trials):
            t0 = time.perf_counter()
            thetas = optimiser.ask()
            t1 = time.perf_counter()
            if getattr(optimiser, "needs_curves", False):
                returns = _evaluate_curves(objective, optimiser, thetas, seed, t, samples)
            else:
                returns = _evaluate_trial(objective, thetas, seed, t, samples, executor, workers)
            t2 = time.perf_counter()
            optimiser.tell(thetas, returns.mean(axis=1))
            recommendation = optimiser.recommend()
            t3 = time.perf_counter()
            record = {
                "trial": t,
                "thetas": thetas.tolist(),
                "returns": returns.tolist(),
                "seed": {"entropy": seed, "trial": t},
                "recommendation": recommendation.tolist(),
                "timing": {"ask": t1 - t0, "evaluate": t2 - t1, "tell": t3 - t2, "at": time.time()},
                "state": optimiser.state_dict(),
            }
            if trial_log is not None:
                trial_log.append(record)
            history.append(record)
            if bar is not None:
                bar.update(1)
            if on_trial is not None:
                on_trial(t + 1)
    finally:
        if trial_log is not None:
            trial_log.close()
        if bar is not None:
            bar.close()
    return _result(history, optimiser, seed, samples)


def _evaluate_trial(
    objective: Objective,
    thetas: np.ndarray,
    seed: int,
    trial: int,
    samples: int,
    executor: Executor | None,
    workers: int,
) -> np.ndarray:
    if executor is None:
        returns = evaluate(objective, thetas, seed, trial, samples)
    else:
        chunks = np.array_split(np.arange(len(thetas)), min(workers, len(thetas)))
        futures = [
            executor.submit(evaluate, objective, thetas[c], seed, trial, samples, int(c[0]))
            for c in chunks
        ]
        returns = np.concatenate([f.result() for f in futures], axis=0)
    bad = np.argwhere(~np.isfinite(returns))
    if bad.size:
        i, s = (int(v) for v in bad[0])
        raise ValueError(
            f"objective returned {returns[i, s]} for candidate {i}, sample {s} of trial "
            f"{trial} (theta = {thetas[i].tolist()}); returns must be finite"
        )
    return returns


def _evaluate_curves(
    objective: Objective,
    optimiser: Optimiser,
    thetas: np.ndarray,
    seed: int,
    trial: int,
    samples: int,
) -> np.ndarray:
    """A trial for an optimiser that learns from threshold curves: episodes recorded, in process.

    The objective's ``curves(thetas, rngs) -> (curves, returns)`` runs one
    episode per generator (those of :func:`evaluate`, in candidate-major
    order); the optimiser gets the curves, the log the returns.
    """
    curves_of = getattr(objective, "curves", None)
    if not callable(curves_of):
        raise TypeError(
            f"{type(optimiser).__name__} learns from threshold curves; the objective "
            f"{type(objective).__name__} has no curves(thetas, rngs) method"
        )
    rngs = [episode_rng(seed, trial, i, s) for i in range(len(thetas)) for s in range(samples)]
    curves, returns = curves_of(np.repeat(thetas, samples, axis=0), rngs)
    optimiser.observe(curves)  # type: ignore[attr-defined]
    return np.asarray(returns, dtype=float).reshape(len(thetas), samples)


def _result(
    history: Sequence[dict[str, Any]], optimiser: Optimiser, seed: int, samples: int
) -> SearchResult:
    d = optimiser.dim
    if history:
        thetas = np.concatenate([np.asarray(h["thetas"], dtype=float) for h in history])
        returns = np.concatenate([np.asarray(h["returns"], dtype=float) for h in history])
        trial = np.concatenate([np.full(len(h["thetas"]), h["trial"]) for h in history])
        recs = np.array([h["recommendation"] for h in history], dtype=float)
        timing = np.array(
            [[h["timing"]["ask"], h["timing"]["evaluate"], h["timing"]["tell"]] for h in history]
        )
    else:
        thetas, returns = np.empty((0, d)), np.empty((0, samples))
        trial, recs, timing = np.empty(0, dtype=int), np.empty((0, d)), np.empty((0, 3))
    return SearchResult(
        thetas=thetas,
        returns=returns,
        trial=trial.astype(int),
        recommendations=recs,
        timing=timing,
        recommendation=recs[-1].copy() if len(recs) else optimiser.recommend(),
        optimiser=optimiser,
        seed=seed,
        samples=samples,
    )


def log_header(objective: Objective, optimiser: Optimiser, seed: int, samples: int) -> dict:
    """The trial-log header of a run: what must match for a log to be continued.

    Examples
    --------
    >>> from activetouch.search import XNES, benchmark
    >>> f = benchmark("paraboloid")
    >>> sorted(log_header(f, XNES(f.bounds, rng=0), seed=0, samples=1))
    ['initial_state', 'objective', 'optimiser', 'samples', 'seed']
    """
    return {
        "optimiser": optimiser.config,
        "initial_state": _digest(optimiser.state_dict()),
        "seed": seed,
        "samples": samples,
        "objective": repr(objective)[:300],
    }


def _digest(state: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(state, sort_keys=True).encode()).hexdigest()


def _workers(executor: Executor) -> int:
    """How many chunks to split a trial into: the executor's worker count if it tells."""
    count = getattr(executor, "_max_workers", None)
    client = getattr(executor, "_client", None)
    if count is None and client is not None:
        count = sum(client.nthreads().values())
    return max(1, int(count or os.cpu_count() or 1))


def _progress(total: int, done: int) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=done, unit="trial")
