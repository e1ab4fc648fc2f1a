"""Learning runs: repeated direct policy search on a task, logged, resumable and summarised."""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.experiments.brute_force import grid_returns
from activetouch.experiments.task_spec import TaskSpec
from activetouch.search import Bounds, SearchResult, make_optimiser, optimise
from activetouch.tasks.task import Task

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
    for wall times. With an ``executor``, the runs themselves go to its
    workers, one run per job; each run's numbers depend only on the seed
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
        Runs the runs in parallel (a process pool, or a Dask client's executor).
    options : dict, optional
        Extra optimiser options (e.g. ``{"kappa": 2.0}``).
    progress : bool
        A progress bar per run (only for runs in this process).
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
    out.mkdir(parents=True, exist_ok=True)
    if int(trials) < 1 or int(runs) < 1 or int(samples) < 1:
        raise ValueError("trials, runs and samples must be >= 1")
    make_optimiser(optimiser, Bounds(*spec.task.param_bounds), rng=0)  # a bad name fails here
    if optimiser.startswith("bayes") and int(trials) < int(init):
        raise ValueError(f"trials ({trials}) must be at least the initial design ({init})")
    config = {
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
    _check_config(out / "config.json", config)
    task = spec.task
    summary = LearnSummary(config, repr(task), list(task.param_names))
    jobs = [(spec, config, out, r) for r in range(int(runs))]
    if executor is None:
        done = (_run(*job, progress=progress) for job in jobs)
    else:
        done = (f.result() for f in [executor.submit(_run, *job) for job in jobs])
    for run in done:
        summary.runs.append(run)
        summary.save(out / "summary.json")
    if results is not None:
        results.extend(_replay(spec, config, out, r) for r in range(int(runs)))
    return summary


def _optimiser(spec: TaskSpec, config: dict[str, Any], run: int):
    options = dict(config["options"])
    if config["optimiser"].startswith("bayes"):
        options.setdefault("n_init", config["init"])
    bounds = Bounds(*spec.task.param_bounds)
    return make_optimiser(config["optimiser"], bounds, rng=_seed(config["seed"], run, 0), **options)


def _search(spec, config, out: Path, run: int, progress: bool = False) -> SearchResult:
    return optimise(
        spec,
        _optimiser(spec, config, run),
        config["trials"],
        config["samples"],
        log=out / f"run-{run:02d}.jsonl",
        seed=_seed(config["seed"], run, 1),
        progress=progress,
    )


def _replay(spec, config, out: Path, run: int) -> SearchResult:
    """A finished run's result, rebuilt from its complete trial log (no new trials)."""
    return _search(spec, config, out, run)


def _run(spec: TaskSpec, config: dict[str, Any], out: Path, run: int, progress: bool = False):
    """One learning run (the unit of work of a parallel ``learn``)."""
    _one_torch_thread_in_workers()
    start = time.perf_counter()
    result = _search(spec, config, out, run, progress)
    task = spec.task
    n_eval = config["evaluate"] or (20_000 if isinstance(task, Task) and task.vectorised else 100)
    rec = result.recommendation
    rng = np.random.default_rng(_seed(config["seed"], run, 2))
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


def _one_torch_thread_in_workers() -> None:
    """Parallel runs are the parallelism: keep each worker's torch (BO) to one thread."""
    import multiprocessing
    import sys

    if multiprocessing.parent_process() is not None and "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _check_config(path: Path, config: dict[str, Any]) -> None:
    """Record the configuration of a directory, or refuse one that was made by another."""
    text = json.dumps(config, indent=2, sort_keys=True)
    if path.is_file():
        previous = json.loads(path.read_text())
        if previous != json.loads(text):
            changed = sorted(
                k for k in set(previous) | set(config) if previous.get(k) != config.get(k)
            )
            raise ValueError(
                f"{path.parent} holds a run with a different configuration "
                f"(differs in {', '.join(changed)}); use a new --out directory or --resume it"
            )
        return
    path.write_text(text)


def load_config(directory: str | os.PathLike) -> dict[str, Any]:
    """The configuration a learning directory was started with (for ``--resume``)."""
    path = Path(directory) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{directory} has no config.json: it is not a learning run")
    return json.loads(path.read_text())
