"""What a finished command reports: the files and tables of ``learn`` and ``surface``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from activetouch.experiments.brute_force import BruteForce
from activetouch.experiments.learning import LearnSummary
from activetouch.experiments.run_directory import write_atomically
from activetouch.experiments.task_spec import TaskSpec
from activetouch.search import SearchResult


def report_learning(
    spec: TaskSpec,
    optimiser: str,
    out: Path,
    summary: LearnSummary,
    results: list[SearchResult],
    seed: int,
    brute_force: tuple[int, int] | None = None,
    bf_samples: int = 200,
    progress: bool = True,
) -> None:
    """Brute force (if asked), plots and the table of a finished :func:`learn` run.

    Writes ``brute_force.json`` (with ``brute_force``), one convergence plot
    per run, ``runs.png`` and, for Bayesian optimisers, the GP's
    ``response-surface.png`` to ``out``; prints each run's recommendation
    and estimated return, and how many runs came within 5% of the
    brute-force optimum.

    Parameters
    ----------
    spec : TaskSpec
        The task learned.
    optimiser : str
        The optimiser's registry name.
    out : Path
        The run directory.
    summary : LearnSummary
        What :func:`learn` returned.
    results : list of SearchResult
        The runs' results (``learn(..., results=...)``).
    seed : int
        The run's seed (seeds the brute force).
    brute_force : (int, int), optional
        A ``T x F`` grid on which to compute the brute-force optimum.
    bf_samples : int
        Episodes per brute-force cell.
    progress : bool
        Show what is being computed on stderr.
    """
    from activetouch.experiments import plots
    from activetouch.experiments.brute_force import brute_force_optimum
    from activetouch.experiments.progress import working

    task = spec.task
    names = list(task.param_names)
    optimum = None
    if brute_force:
        t, f = brute_force
        lo, hi = task.param_bounds
        with working(f"brute force ({t} x {f} x {bf_samples} episodes)", progress):
            optimum = brute_force_optimum(
                task,
                (np.linspace(lo[0], hi[0], t), np.linspace(lo[1], hi[1], f)),
                bf_samples,
                np.random.default_rng(np.random.SeedSequence([seed, 7])),
            )
        write_atomically(out / "brute_force.json", json.dumps(optimum.to_dict()))
    for i, result in enumerate(results):
        plots.convergence(
            result,
            names,
            out / f"run-{i:02d}-convergence.png",
            title=f"{optimiser} on {spec.name}, run {i}",
        )
    plots.run_boxes(
        {optimiser: summary}, out / "runs.png", optimum, title=f"{spec.name}: {optimiser}"
    )
    if results and optimiser.startswith("bayes"):
        lo, hi = task.param_bounds
        plots.response_surface(
            results[0].optimiser,
            (np.linspace(lo[0], hi[0], 40), np.linspace(lo[1], hi[1], 40)),
            out / "response-surface.png",
            names=tuple(names),
            title=f"{optimiser} on {spec.name}: GP posterior mean, run 0",
        )
    print(
        f"{'run':>4}  "
        + "".join(f"{n:>14}" for n in names)
        + f"{'return':>10}{'se':>8}{'trials':>8}"
    )
    for r in summary.runs:
        print(
            f"{r.run:>4}  "
            + "".join(f"{v:>14.3f}" for v in r.recommendation)
            + f"{r.estimated_return:>10.3f}{r.estimated_se:>8.3f}{r.trials:>8}"
        )
    if optimum is not None:
        within = int(optimum.within(summary.returns()).sum())
        print(
            f"brute-force optimum {optimum.theta.round(3).tolist()} return {optimum.value:.3f}; "
            f"{within} of {len(summary.runs)} runs within 5%"
        )
    if results and hasattr(results[0].optimiser, "pareto_front"):
        report_tradeoff(results[0].optimiser, out / "pareto.png", f"{spec.name}, run 0")
    print(f"wrote {out / 'summary.json'} and plots", file=sys.stderr)


def report_tradeoff(
    optimiser, path: Path, title: str, costs: tuple[float, ...] = (1.0, 0.1, 0.01, 0.001)
) -> None:
    """Print a curve optimiser's policy for every cost per tap and draw its Pareto front.

    ``optimiser`` is a :class:`~activetouch.search.curve_bo.ThresholdCurveBO`
    after a run; the expected taps and error rates printed are its model's.
    """
    from activetouch.experiments import plots

    thetas, taps, error = optimiser.tradeoff()
    print("the same run's policy for each cost per tap (model's expected taps and error):")
    for c in costs:
        theta = optimiser.recommend(c=c)
        i = int(np.argmin(np.abs(thetas - theta).sum(axis=1)))
        print(
            f"  c = {c:<6g} threshold {theta[0]:.2f}, focal point {theta[1]:6.1f} mm: "
            f"{taps[i]:5.2f} taps, error rate {error[i]:.3f}"
        )
    plots.pareto(optimiser, path, costs=costs, title=f"{title}: the learnt trade-off")


def report_surface(
    spec: TaskSpec,
    bf: BruteForce,
    out: Path,
    seconds: float,
    noise: bool,
    rng: np.random.Generator,
) -> None:
    """Save and show a brute-force surface (``activetouch surface``).

    Writes ``brute_force.json`` (the optimum, the task and the seconds it
    took), ``surface.png`` and, with ``noise`` and a focal perception task,
    ``noise-levels.png`` (figure 4.4) to ``out``; prints the best cell.

    Parameters
    ----------
    spec : TaskSpec
        The task whose surface it is.
    bf : BruteForce
        What :func:`~activetouch.experiments.brute_force.brute_force_optimum` returned.
    out : Path
        Output directory.
    seconds : float
        Time the surface took, s.
    noise : bool
        Also plot returns averaged over 1/10/100 episodes.
    rng : numpy.random.Generator
        Draws the episodes of the noise plot.
    """
    from activetouch.experiments import plots
    from activetouch.tasks.perception import FocalPerceptionTask

    task = spec.task
    t, f, samples = len(bf.grid[0]), len(bf.grid[1]), bf.samples
    lo, hi = task.param_bounds
    write_atomically(
        out / "brute_force.json",
        json.dumps({**bf.to_dict(), "task": repr(task), "seconds": seconds}),
    )
    names = tuple(task.param_names)
    plots.surface(
        bf.grid,
        bf.mean,
        out / "surface.png",
        names=names,
        mark=bf.theta,
        optimum_value=bf.value,
        title=f"{spec.name}: mean return over {samples} episodes",
    )
    if noise and isinstance(task, FocalPerceptionTask):
        plots.noise_levels(
            task, float(bf.theta[0]), np.linspace(lo[1], hi[1], 81), out / "noise-levels.png", rng
        )
    print(
        f"{t} x {f} x {samples} surface in {seconds:.1f} s; best {names[0]} "
        f"{bf.theta[0]:.3f}, {names[1]} {bf.theta[1]:.2f}: return {bf.value:.4f} "
        f"(+- {bf.value_se:.4f}, fresh episodes); worst cell {bf.mean.min():.3f}"
    )
    print(f"wrote {out}/surface.png and brute_force.json", file=sys.stderr)
