"""The main job of ``make demo``: learn the curvature policy from threshold curves and check it."""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from activetouch.experiments import plots
from activetouch.experiments.brute_force import brute_force_optimum
from activetouch.experiments.learning import learn
from activetouch.experiments.progress import working
from activetouch.experiments.reporting import report_tradeoff
from activetouch.experiments.run_directory import check_output_directory
from activetouch.experiments.task_spec import TaskSpec
from activetouch.tasks.perception import CURVATURE

DEMO_FILES = ("config.json", "summary.json", "run-00.jsonl")
DEMO_OPTIMISER = "curve-bo"
PARETO_COSTS = (1.0, 0.1, 0.01, 0.001)


def run_demo(
    out: str | os.PathLike = "runs/demo", seed: int = 0, progress: bool = True, echo=print
) -> dict[str, Any]:
    """A complete experiment in about a minute (dissertation section 4.1.5).

    Builds (or loads from the cache) the simulated curvature data, finds the
    brute-force optimum of the active focal policy at ``c = 0.1``, learns the
    policy with :class:`~activetouch.search.curve_bo.ThresholdCurveBO` (100
    trials, one episode each, every episode's whole threshold curve used),
    estimates the learned policy's return on fresh episodes, prints a short
    comparison, the taps used and the same run's policies for other costs
    per tap, and writes the plots (the Pareto front ``pareto.png`` among
    them) to ``out``.

    Returns
    -------
    dict
        The figures printed: optimum, recommendation, their returns, the
        ratio, whether the learned policy is within 5% of the optimum, and
        the taps learning used.
    """
    out = check_output_directory(out)
    out.mkdir(parents=True, exist_ok=True)
    for name in DEMO_FILES:  # a demo always learns afresh
        (out / name).unlink(missing_ok=True)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    start = time.perf_counter()
    spec = TaskSpec(CURVATURE.name, {"c": 0.1})
    task = spec.task
    ready = time.perf_counter() - start
    echo(f"curvature task (5 cylinders, simulated TacTip): ready in {ready:.1f} s")

    t0 = time.perf_counter()
    grid = (np.linspace(0.05, 0.95, 19), np.linspace(-38.0, -2.0, 19))
    with working("brute-force surface (19 x 19 x 400 episodes)", progress):
        optimum = brute_force_optimum(task, grid, 400, rng, refine=10, refine_samples=10_000)
    echo(
        f"brute-force surface ({grid[0].size} x {grid[1].size} x 400 episodes): "
        f"{time.perf_counter() - t0:.1f} s"
    )

    t0 = time.perf_counter()
    results: list = []
    summary = learn(
        spec,
        DEMO_OPTIMISER,
        out,
        trials=100,
        samples=1,
        runs=1,
        seed=seed,
        evaluate=20_000,
        progress=progress,
        results=results,
    )
    run = summary.runs[0]
    learnt = results[0].optimiser
    taps = int(learnt.curves.taps.sum())
    learning = time.perf_counter() - t0
    echo(
        f"BO over the focal point with threshold curves (curve-bo, 100 single episodes, "
        f"{taps} taps): {learning:.1f} s"
    )

    ratio = run.estimated_return / optimum.value
    within = bool(optimum.within([run.estimated_return])[0])
    echo("")
    echo(f"{'':26}{'threshold':>10}{'focal (mm)':>12}{'return':>10}")
    echo(
        f"{'brute-force optimum':26}{optimum.theta[0]:>10.3f}{optimum.theta[1]:>12.1f}"
        f"{optimum.value:>10.3f}"
    )
    echo(
        f"{'curve-bo, 100 episodes':26}{run.recommendation[0]:>10.3f}"
        f"{run.recommendation[1]:>12.1f}{run.estimated_return:>10.3f}"
    )
    echo("")
    verdict = "within" if within else "NOT within"
    echo(
        f"the learned policy's return is {ratio:.3f} x the optimum's: {verdict} 5% of the "
        f"brute-force optimum (returns from 20,000 and 10,000 fresh episodes); "
        f"learning used {taps} taps"
    )
    echo("")
    report_tradeoff(learnt, out / "pareto.png", "curvature, 100 episodes", PARETO_COSTS)

    plots.surface(
        optimum.grid,
        optimum.mean,
        out / "surface.png",
        mark=optimum.theta,
        optimum_value=optimum.value,
        points=results[0].thetas,
        title="curvature, c = 0.1: mean return and the episodes' focal points (cap 0.6)",
    )
    plots.convergence(
        results[0],
        list(task.param_names),
        out / "convergence.png",
        title="curve-bo on curvature, c = 0.1",
    )
    echo(f"plots and trial log in {out}/")
    return {
        "optimum_theta": optimum.theta.tolist(),
        "optimum_return": optimum.value,
        "recommendation": run.recommendation,
        "return": run.estimated_return,
        "ratio": ratio,
        "within_5_percent": bool(within),
        "taps": taps,
    }
