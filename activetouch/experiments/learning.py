"""Learning runs: repeated direct policy search on a task, logged, resumable and summarised."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.errors import ConfigurationError
from activetouch.experiments.brute_force import grid_returns
from activetouch.experiments.progress import RunsProgress
from activetouch.experiments.run_directory import RunDirectory, load_config
from activetouch.experiments.task_spec import TaskSpec
from activetouch.search import Bounds, SearchResult, make_optimiser, optimise
from activetouch.search.loop import log_header
from activetouch.search.registry import optimiser_class
from activetouch.search.trial_log import TrialLog
from activetouch.tasks.task import Task
from activetouch.tasks.threshold_curves import check_threshold_independent
from activetouch.threads import limited_threads, one_thread_in_workers

__all__ = ["LearnSummary", "RunResult", "learn", "learning_config", "load_config"]

SUMMARY_VERSION = 1


@dataclass
class RunResult:
    """One learning run: what it recommended and how good that is.

    Attributes
    ----------
    run : int
        Run index.
    recommendation : list of float
        The optimiser's final recommendation (policy parameters).
    estimated_return : float
        Mean return of the recommendation over fresh episodes.
    estimated_se : float
        Standard error of that mean.
    trials : int
        Trials run.
    episodes : int
        Episodes spent on learning (trials x candidates x samples).
    wall_time : float
        Seconds the run took in this process (a resumed run counts only
        the time since it was resumed).
    log : str
        The run's trial log, relative to the output directory.
    """

    run: int
    recommendation: list[float]
    estimated_return: float
    estimated_se: float
    trials: int
    episodes: int
    wall_time: float
    log: str


@dataclass
class LearnSummary:
    """All runs of one ``learn`` call, as written to ``summary.json``."""

    config: dict[str, Any]
    task: str
    param_names: list[str]
    runs: list[RunResult] = field(default_factory=list)

    def recommendations(self) -> np.ndarray:
        """Recommended parameters of every run, shape (runs, d)."""
        return np.array([r.recommendation for r in self.runs], dtype=float)

    def returns(self) -> np.ndarray:
        """Estimated return of every run's recommendation, shape (runs,)."""
        return np.array([r.estimated_return for r in self.runs], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        rec, ret = self.recommendations(), self.returns()
        return {
            "version": SUMMARY_VERSION,
            "config": self.config,
            "task": self.task,
            "param_names": self.param_names,
            "runs": [asdict(r) for r in self.runs],
            "aggregate": {
                "recommendation_mean": rec.mean(axis=0).tolist() if len(rec) else [],
                "recommendation_sd": rec.std(axis=0).tolist() if len(rec) else [],
                "return_mean": float(ret.mean()) if len(ret) else None,
                "return_sd": float(ret.std()) if len(ret) else None,
            },
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``summary.json`` (atomically)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2))
        tmp.replace(path)
        return path


def _seed(seed: int, run: int, purpose: int) -> int:
    return int(np.random.SeedSequence([seed, run, purpose]).generate_state(1)[0])


@limited_threads(1)  # reproducible whatever OPENBLAS_NUM_THREADS says, and fastest
def learn(
    spec: TaskSpec,
    optimiser: str,
    out: str | os.PathLike,
    trials: int = 100,
    init: int = 36,
    samples: int = 1,
    runs: int = 10,
    seed: int = 0,
    evaluate: int | None = None,
    executor: Executor | None = None,
    options: dict[str, Any] | None = None,
    progress: bool = True,
    results: list[SearchResult] | None = None,
) -> LearnSummary:
    """Run direct policy search ``runs`` times and summarise the recommendations.

    Every run has its own trial log (``run-NN.jsonl``) in ``out``; calling
    ``learn`` again with the same arguments on the same directory resumes
    each run where its log ends (an interrupted run loses nothing and
    repeats nothing), so the summary equals an uninterrupted one's except
    for wall times. Everything is checked before anything is written (the
    task, the optimiser and its options, then every existing log): a call
    that fails leaves the directory as it was. The directory is held by one
    process at a time (:class:`~activetouch.experiments.run_directory.RunDirectory`);
    another call on it meanwhile raises
    :class:`~activetouch.errors.RunDirectoryBusy`. With an ``executor``, the
    runs themselves go to its workers, one run per job; each run's numbers depend only on the seed
    and the run index, so the summary is the same whichever executor (or
    none) computes it.

    Parameters
    ----------
    spec : TaskSpec
        The task.
    optimiser : str
        A name of :data:`activetouch.search.OPTIMISERS` (e.g. ``"bayes-ucb"``).
    out : path
        Output directory (created); it must be reachable by the executor's
        workers (a shared file system for a cluster).
    trials : int
        Trials per run (for Bayesian optimisation: including ``init``).
    init : int
        Initial stratified design of Bayesian optimisation (e.g. 36 = 6 x 6).
    samples : int
        Episodes averaged per candidate.
    runs : int
        Independent runs.
    seed : int
        Seed of everything (optimiser draws and episodes) of every run.
    evaluate : int, optional
        Fresh episodes to estimate each recommendation's return (default:
        20,000 for the vectorised tasks, 100 otherwise).
    executor : concurrent.futures.Executor, optional
        Runs the runs in parallel (a process pool, or a Dask client's
        executor). If the call is interrupted (Ctrl-C) or fails, work not
        started is cancelled, and an executor with a ``terminate()`` method
        (:class:`~activetouch.search.worker_pool.WorkerPool`) is stopped
        before the directory is released.
    options : dict, optional
        Extra optimiser options (e.g. ``{"kappa": 2.0}``).
    progress : bool
        One bar over all trials of all runs ("run 2/3", overall ETA); with
        an executor, trials are counted from the runs' logs.
    results : list, optional
        If given, each run's :class:`~activetouch.search.SearchResult` is
        appended (for plotting).

    Examples
    --------
    >>> import tempfile
    >>> spec = TaskSpec("curvature", {"c": 0.1})
    >>> s = learn(spec, "xnes", tempfile.mkdtemp(), trials=3, runs=2, evaluate=1000,
    ...           progress=False)
    >>> [r.trials for r in s.runs], s.recommendations().shape
    ([3, 3], (2, 2))
    """
    out = Path(out)
    config = learning_config(spec, optimiser, trials, init, samples, runs, seed, evaluate, options)
    with RunDirectory(out).hold(config):
        logs = {r: out / f"run-{r:02d}.jsonl" for r in range(config["runs"])}
        complete = _check_logs(spec, config, logs)
        task = spec.task
        summary = LearnSummary(config, repr(task), list(task.param_names))
        summary.runs = [r for r in _summarised(out, config) if complete.get(r.run)]
        todo = [r for r in range(config["runs"]) if r not in {s.run for s in summary.runs}]
        bar = RunsProgress(config["runs"], config["trials"], enabled=progress)
        try:
            for r in summary.runs:
                bar.trials(r.run, r.trials)
            for run in _runs(spec, config, out, todo, executor, bar, logs):
                summary.runs = sorted([*summary.runs, run], key=lambda s: s.run)
                summary.save(out / "summary.json")
        finally:
            bar.close()
        if results is not None:
            results.extend(_replay(spec, config, out, r) for r in range(config["runs"]))
    return summary


def learning_config(
    spec: TaskSpec,
    optimiser: str,
    trials: int = 100,
    init: int = 36,
    samples: int = 1,
    runs: int = 10,
    seed: int = 0,
    evaluate: int | None = None,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The configuration of a learning run, checked in full before anything is written.

    Builds the task and the optimiser of run 0 with its options, so a bad
    optimiser name, option or value fails here with
    :class:`~activetouch.errors.ConfigurationError`.

    Examples
    --------
    >>> spec = TaskSpec("curvature", {"c": 0.1})
    >>> learning_config(spec, "xnes", options={"nonsense": 1})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    activetouch.errors.ConfigurationError: bad options for optimiser 'xnes': ...
    """
    for name, value, low in (("trials", trials, 1), ("runs", runs, 1), ("samples", samples, 1)):
        _check_count(name, value, low)
    _check_count("seed", seed, 0)
    if evaluate is not None:
        _check_count("evaluate", evaluate, 1)
    bayesian = optimiser.startswith("bayes")
    if bayesian:
        _check_count("init", init, 2)
        if int(trials) < int(init):
            raise ConfigurationError(
                f"trials ({trials}) must be at least the initial design ({init})"
            )
    config: dict[str, Any] = {
        "task": spec.name,
        "task_arguments": spec.arguments,
        "optimiser": optimiser,
        "trials": int(trials),
        "init": int(init),
        "samples": int(samples),
        "runs": int(runs),
        "seed": int(seed),
        "evaluate": evaluate,
        "options": options or {},
    }
    try:
        json.dumps(config, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"the configuration cannot be recorded as JSON: {exc}") from None
    try:
        task = spec.task
    except (ValueError, TypeError) as exc:
        raise ConfigurationError(f"task {spec.name!r}: {exc}") from None
    try:
        _optimiser(spec, config, 0)
    except (ValueError, TypeError) as exc:
        message = str(exc)
        if config["options"] and not any(k in message for k in config["options"]):
            message += f" (options {json.dumps(config['options'])})"
        raise ConfigurationError(message) from None
    del task
    return config


def _check_count(name: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ConfigurationError(f"{name} must be an integer >= {low}, got {value!r}")


def _check_logs(spec: TaskSpec, config: dict[str, Any], logs: dict[int, Path]) -> dict[int, bool]:
    """Whether each run's log is complete; every log is checked before any is written."""
    complete = {}
    for run, path in logs.items():
        optimiser = _optimiser(spec, config, run)
        header = log_header(spec, optimiser, _seed(config["seed"], run, 1), config["samples"])
        complete[run] = TrialLog(path).check(header) >= config["trials"]
    return complete


def _summarised(out: Path, config: dict[str, Any]) -> list[RunResult]:
    """The runs an earlier call finished and recorded in ``summary.json`` (same config)."""
    try:
        data = json.loads((out / "summary.json").read_text())
        if data.get("config") != config:
            return []
        return [RunResult(**r) for r in data["runs"]]
    except (OSError, ValueError, KeyError, TypeError):
        return []  # rewritten from the logs


def _runs(
    spec: TaskSpec,
    config: dict[str, Any],
    out: Path,
    todo: list[int],
    executor: Executor | None,
    bar: RunsProgress,
    logs: dict[int, Path],
) -> Iterator[RunResult]:
    """Run the runs ``todo``, in this process or on the executor, as they finish."""
    if executor is None:
        for r in todo:
            bar.start(r)
            yield _run(spec, config, out, r, bar=bar)
        return
    futures = {executor.submit(_run, spec, config, out, r): r for r in todo}
    pending = set(futures)
    try:
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            bar.watch_logs({futures[f]: logs[futures[f]] for f in pending})
            for future in sorted(done, key=futures.__getitem__):
                run = future.result()
                bar.trials(run.run, run.trials)
                yield run
            bar.runs_done(len(futures) - len(pending))
    finally:
        running = [f for f in pending if not f.cancel()]
        terminate = getattr(executor, "terminate", None)
        if running and callable(terminate):
            terminate()  # stop the workers' logs before the directory is let go


def _optimiser(spec: TaskSpec, config: dict[str, Any], run: int):
    options = dict(config["options"])
    if config["optimiser"].startswith("bayes"):
        options.setdefault("n_init", config["init"])
    if getattr(optimiser_class(config["optimiser"]), "needs_curves", False):
        # an optimiser of threshold curves chooses for the task's cost and threshold
        options.setdefault("cost", spec.task.c)
        options.setdefault("threshold_index", check_threshold_independent(spec.task.family))
    bounds = Bounds(*spec.task.param_bounds)
    return make_optimiser(config["optimiser"], bounds, rng=_seed(config["seed"], run, 0), **options)


def _search(
    spec, config, out: Path, run: int, on_trial: Callable[[int], None] | None = None
) -> SearchResult:
    return optimise(
        spec,
        _optimiser(spec, config, run),
        config["trials"],
        config["samples"],
        log=out / f"run-{run:02d}.jsonl",
        seed=_seed(config["seed"], run, 1),
        on_trial=on_trial,
    )


def _replay(spec, config, out: Path, run: int) -> SearchResult:
    """A finished run's result, rebuilt from its complete trial log (no new trials)."""
    return _search(spec, config, out, run)


def _run(
    spec: TaskSpec,
    config: dict[str, Any],
    out: Path,
    run: int,
    bar: RunsProgress | None = None,
) -> RunResult:
    """One learning run (the unit of work of a parallel ``learn``)."""
    one_thread_in_workers()  # parallel runs are the parallelism
    start = time.perf_counter()
    result = _search(spec, config, out, run, None if bar is None else partial(bar.trials, run))
    task = spec.task
    n_eval = config["evaluate"] or (20_000 if isinstance(task, Task) and task.vectorised else 100)
    rec = result.recommendation
    rng = np.random.default_rng(_seed(config["seed"], run, 2))
    if bar is not None:
        bar.stage(f"evaluating on {n_eval:,} fresh episodes")
    fresh = grid_returns(task, rec[None, :], n_eval, rng)[0]
    return RunResult(
        run,
        rec.tolist(),
        float(fresh.mean()),
        float(fresh.std() / np.sqrt(n_eval)),
        result.trials,
        int(result.returns.size),
        time.perf_counter() - start,
        f"run-{run:02d}.jsonl",
    )
