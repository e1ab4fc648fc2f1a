"""Reproduce the experiments of dissertation chapter 4 on the simulated TacTip.

Run by hand, from the project root:

    .venv/bin/python benchmarks/chapter4.py --section 4.1 --workers 2
    .venv/bin/python benchmarks/chapter4.py --section 4.2 --workers 2
    .venv/bin/python benchmarks/chapter4.py --section 4.3 --workers 2

Each experiment is a set of learning runs (``activetouch.experiments.learn``)
in its own directory under ``--out`` (default ``runs/chapter4``): rerunning
the command continues an interrupted reproduction where it stopped. The
figures (PNG + JSON data) and ``results-<section>.json`` (every number
``docs/results.md`` quotes) go to ``--figures`` (default
``docs/figures/chapter4``). ``--quick`` shrinks every budget, to check the
pipeline in a few minutes. ``--redraw`` draws every figure in ``--figures``
again from its stored JSON data (in the current style), without rerunning.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from activetouch.experiments import TaskSpec, brute_force_optimum, learn, plots
from activetouch.search import TrialLog

C_VALUES = (1.0, 0.1, 0.01, 0.001)


class Reproduction:
    """Shared settings and bookkeeping of one section's experiments."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out = Path(args.out)
        self.figures = Path(args.figures)
        self.figures.mkdir(parents=True, exist_ok=True)
        self.quick = args.quick
        self.results: dict = {"section": args.section, "quick": args.quick, "experiments": {}}
        ctx = multiprocessing.get_context("spawn")
        self.pool = ProcessPoolExecutor(args.workers, mp_context=ctx) if args.workers > 1 else None
        self.started = time.perf_counter()

    def budget(self, full: int, quick: int) -> int:
        return quick if self.quick else full

    def learn(self, key: str, spec: TaskSpec, optimiser: str, **kwargs) -> dict:
        """One experiment: ``runs`` learning runs; its summary joins the results."""
        t0 = time.perf_counter()
        runs: list = []
        summary = learn(
            spec,
            optimiser,
            self.out / key,
            executor=self.pool,
            progress=False,
            results=runs,
            **kwargs,
        )
        seconds = time.perf_counter() - t0
        data = summary.to_dict()
        data["seconds"] = seconds
        data["trial_seconds"] = trial_seconds(self.out / key)
        self.results["experiments"][key] = data
        print(
            f"  {key}: {len(summary.runs)} runs of {optimiser} in {seconds:.0f} s; "
            f"returns {np.round(summary.returns(), 3).tolist()}",
            flush=True,
        )
        self.save()
        return {"summary": summary, "results": runs}

    def optimum(self, key, task, grid, samples: int, seed: int, refine_samples=None):
        t0 = time.perf_counter()
        bf = brute_force_optimum(
            task,
            grid,
            samples,
            np.random.default_rng(seed),
            refine=10,
            refine_samples=refine_samples or self.budget(20_000, 2_000),
        )
        self.results.setdefault("optima", {})[key] = {
            **bf.to_dict(),
            "seconds": time.perf_counter() - t0,
        }
        print(
            f"  optimum {key}: {np.round(bf.theta, 3).tolist()} -> {bf.value:.4f} "
            f"(+- {bf.value_se:.4f})",
            flush=True,
        )
        self.save()
        return bf

    def save(self) -> None:
        self.results["seconds"] = time.perf_counter() - self.started
        path = self.figures / f"results-{self.args.section}.json"
        path.write_text(json.dumps(self.results, indent=1))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
        self.save()
        print(f"section {self.args.section} done in {time.perf_counter() - self.started:.0f} s")


def trial_seconds(directory: Path) -> float:
    """Time spent in the trials (ask, episodes, tell) of every run logged in ``directory``.

    Summed from the trial logs, so it counts the work of earlier, interrupted
    invocations that a resumed one skips (whose own wall time is then short).
    """
    total = 0.0
    for log in sorted(directory.glob("run-*.jsonl")):
        for record in TrialLog(log).read()[1]:
            timing = record["timing"]
            total += timing["ask"] + timing["evaluate"] + timing["tell"]
    return total


def within(summary, optimum) -> dict[str, int]:
    """How many runs' returns are within 5% and within 10% of the optimum's."""
    returns = summary.returns()
    return {f"within_{int(100 * f)}": int(optimum.within(returns, f).sum()) for f in (0.05, 0.1)}


def section_4_1(rep: Reproduction) -> None:
    """Curvature perception (section 4.1)."""
    fig = rep.figures
    spec = {c: TaskSpec("curvature", {"c": c}) for c in C_VALUES}
    task = spec[0.1].task
    lo, hi = task.param_bounds
    grid = (
        np.linspace(lo[0], hi[0], rep.budget(20, 8)),
        np.linspace(lo[1], hi[1], 40 if not rep.quick else 10),
    )
    optima = {}
    for c in C_VALUES:  # figure 4.2: the objective for each c
        bf = rep.optimum(f"curvature-c{c:g}", spec[c].task, grid, rep.budget(100, 20), seed=1)
        optima[c] = bf
        plots.surface(
            bf.grid,
            bf.mean,
            fig / f"4.2-curvature-surface-c{c:g}.png",
            mark=bf.theta,
            optimum_value=bf.value,
            title=f"curvature, c = {c:g}: mean of {bf.samples} episodes",
        )
    plots.noise_levels(
        task,
        float(optima[0.1].theta[0]),
        np.linspace(lo[1], hi[1], 81),
        fig / "4.4-curvature-noise-levels.png",
        np.random.default_rng(2),
    )
    best = optima[0.1]
    single, averaged, limited = {}, {}, {}
    for name in ("xges2", "sges2", "reinforce"):  # 4.1.3, stochastic single-sample optimisers
        single[name] = rep.learn(
            f"4.1.3-{name}", spec[0.1], name, trials=rep.budget(10_000, 300), runs=rep.budget(10, 2)
        )
    for name in ("bayes-pi", "bayes-ei", "bayes-ucb"):  # 4.1.3, BO for 500 trials
        single[name] = rep.learn(
            f"4.1.3-{name}",
            spec[0.1],
            name,
            trials=rep.budget(500, 60),
            init=36,
            runs=rep.budget(10, 2),
        )
    plots.run_boxes(
        {k: v["summary"] for k, v in single.items()},
        fig / "4.6-single-sample.png",
        best,
        title="curvature, c = 0.1: single-episode returns",
    )
    for name in ("xges2", "reinforce", "bayes-pi"):  # figure 4.5
        plots.convergence(
            single[name]["results"][0],
            ["threshold", "focal point"],
            fig / f"4.5-convergence-{name}.png",
            title=f"{name}, single-episode returns",
        )
    for name in ("bayes-pi", "bayes-ucb", "xnes", "snes"):  # 4.1.4, returns averaged over 10
        averaged[name] = rep.learn(
            f"4.1.4-{name}",
            spec[0.1],
            name,
            trials=rep.budget(500, 40),
            init=36,
            samples=10,
            runs=rep.budget(10, 2),
        )
    plots.run_boxes(
        {
            **{k: v["summary"] for k, v in single.items() if k.startswith("bayes")},
            **{k + "+": v["summary"] for k, v in averaged.items()},
        },
        fig / "4.8-averaged.png",
        best,
        title="curvature: returns averaged over 10",
    )
    for name in ("xnes", "bayes-ucb"):
        plots.convergence(
            averaged[name]["results"][0],
            ["threshold", "focal point"],
            fig / f"4.7-convergence-{name}-averaged.png",
            title=f"{name}, returns averaged over 10 episodes",
        )
    for name in ("bayes-pi", "bayes-ei", "bayes-ucb"):  # 4.1.5, 36 + 64 trials: the headline
        limited[name] = rep.learn(
            f"4.1.5-{name}", spec[0.1], name, trials=100, init=36, runs=rep.budget(10, 2)
        )
    plots.run_boxes(
        {
            **{k: v["summary"] for k, v in single.items() if k.startswith("bayes")},
            **{k + "-": v["summary"] for k, v in limited.items()},
        },
        fig / "4.9-limited.png",
        best,
        title="curvature: BO with 36 + 64 trials",
    )
    rep.results["headline"] = {
        k: {
            **within(v["summary"], best),
            "runs": len(v["summary"].runs),
        }
        for k, v in limited.items()
    }
    by_c = {}
    for c in C_VALUES:  # 4.1.6, BO-UCB for every c
        by_c[c] = rep.learn(
            f"4.1.6-ucb-c{c:g}", spec[c], "bayes-ucb", trials=100, init=36, runs=rep.budget(10, 2)
        )
        plots.response_surface(
            by_c[c]["results"][0].optimiser,
            grid,
            fig / f"4.10-response-surface-c{c:g}.png",
            title=f"GP posterior mean after 36 + 64 trials, c = {c:g}",
        )
    plots.run_boxes(
        {f"c={c:g}": v["summary"] for c, v in by_c.items()},
        fig / "4.11-by-c.png",
        title="curvature: BO-UCB recommendations for each c",
    )


def section_4_2(rep: Reproduction) -> None:
    """Orientation perception (section 4.2): BO-UCB with thresholds above 0.7."""
    fig = rep.figures
    optima, by_c = {}, {}
    for c in C_VALUES:
        full = TaskSpec("orientation", {"c": c})
        lo, hi = full.task.param_bounds
        grid = (
            np.linspace(lo[0], hi[0], rep.budget(20, 8)),
            np.linspace(lo[1], hi[1], rep.budget(40, 10)),
        )
        bf = rep.optimum(f"orientation-c{c:g}", full.task, grid, rep.budget(100, 20), seed=3)
        plots.surface(
            bf.grid,
            bf.mean,
            fig / f"4.13-orientation-surface-c{c:g}.png",
            mark=bf.theta,
            optimum_value=bf.value,
            names=("threshold", "focal point (mm)"),
            title=f"orientation, c = {c:g}: mean of {bf.samples} episodes",
        )
        spec = TaskSpec("orientation", {"c": c, "threshold_bounds": (0.7, 0.999)})
        lo, hi = spec.task.param_bounds
        restricted = (
            np.linspace(lo[0], hi[0], rep.budget(12, 6)),
            np.linspace(lo[1], hi[1], rep.budget(40, 10)),
        )
        optima[c] = rep.optimum(
            f"orientation-restricted-c{c:g}", spec.task, restricted, rep.budget(200, 20), seed=4
        )
        by_c[c] = rep.learn(
            f"4.2-ucb-c{c:g}", spec, "bayes-ucb", trials=100, init=36, runs=rep.budget(10, 2)
        )
        plots.response_surface(
            by_c[c]["results"][0].optimiser,
            restricted,
            fig / f"4.16-orientation-response-c{c:g}.png",
            title=f"orientation, c = {c:g}: GP posterior mean (36 + 64)",
        )
    plots.run_boxes(
        {f"c={c:g}": v["summary"] for c, v in by_c.items()},
        fig / "4.17-orientation-by-c.png",
        title="orientation: BO-UCB recommendations (threshold > 0.7)",
    )
    rep.results["within"] = {f"{c:g}": within(by_c[c]["summary"], optima[c]) for c in C_VALUES}


def section_4_3(rep: Reproduction) -> None:
    """Contour following (section 4.3): tables 4.2-4.4 and the trajectories."""
    fig = rep.figures
    spec = TaskSpec("contour", {})
    task = spec.task
    rng = np.random.default_rng(5)
    samples = rep.budget(10, 2)

    def terms(theta):
        eps = [task.episode(theta, rng) for _ in range(samples)]
        return {
            "threshold": theta[0],
            "offset": theta[1],
            "taps": float(np.mean([e.taps for e in eps])),
            "active_length": float(np.mean([e.active_length for e in eps])),
            "tracking_error": float(np.mean([e.tracking_error for e in eps])),
            "return": float(np.mean([e.contour_return(task.a, task.b, task.g) for e in eps])),
        }

    rep.results["table_4_2"] = [terms([t, 0.0]) for t in (0.1, 0.3, 0.5, 0.7, 0.9)]
    rep.results["table_4_3"] = [terms([0.5, o]) for o in (-40.0, -20.0, 0.0, 20.0, 40.0)]
    for t in (0.1, 0.3, 0.5, 0.7):  # figure 4.20
        plots.contour_trajectory(
            task.episode([t, 0.0], rng),
            task.world.radius,
            fig / f"4.20-contour-threshold-{t:g}.png",
            title=f"threshold {t:g}, offset 0",
        )
    for o in (-40.0, -20.0, 20.0, 40.0):  # figure 4.21
        plots.contour_trajectory(
            task.episode([0.5, o], rng),
            task.world.radius,
            fig / f"4.21-contour-offset-{o:g}.png",
            title=f"threshold 0.5, offset {o:g} deg",
        )
    lo, hi = task.param_bounds
    grid = (
        np.linspace(lo[0], hi[0], rep.budget(10, 4)),
        # 2.5 degree steps: the return is sharp in the offset around its optimum
        np.linspace(lo[1], hi[1], rep.budget(37, 4)),
    )
    bf = rep.optimum(
        "contour", task, grid, rep.budget(10, 2), seed=6, refine_samples=rep.budget(50, 4)
    )
    plots.surface(
        bf.grid,
        bf.mean,
        fig / "4.22-contour-surface.png",
        mark=bf.theta,
        optimum_value=bf.value,
        names=("threshold", "offset (deg)"),
        title="contour: mean return",
    )
    table = {}
    for name in ("bayes-pi", "bayes-ei", "bayes-ucb"):
        out = rep.learn(
            f"4.3-{name}",
            spec,
            name,
            trials=rep.budget(100, 24),
            init=16,
            runs=rep.budget(3, 2),
            evaluate=rep.budget(50, 5),
        )
        recs = out["summary"].recommendations()
        table[name] = {"threshold": float(recs[:, 0].mean()), "offset": float(recs[:, 1].mean())}
        plots.response_surface(
            out["results"][0].optimiser,
            grid,
            fig / f"4.22-contour-response-{name}.png",
            names=("threshold", "offset (deg)"),
            title=f"contour: {name} GP posterior mean",
        )
        if name == "bayes-ucb":
            theta = table[name]
            plots.contour_trajectory(
                task.episode([theta["threshold"], theta["offset"]], rng),
                task.world.radius,
                fig / "4.23-contour-optimal.png",
                title=f"learned: threshold {theta['threshold']:.2f}, "
                f"offset {theta['offset']:.1f} deg",
            )
    rep.results["table_4_4"] = table


def _stats(values) -> str:
    v = np.asarray(values, dtype=float)
    return f"{v.mean():.3f} ± {v.std():.3f}"


def render(path: Path) -> str:
    """Markdown tables of one section's ``results-<section>.json``."""
    data = json.loads(path.read_text())
    experiments = data.get("experiments", {})
    trials = sum(e.get("trial_seconds", e["seconds"]) for e in experiments.values())
    lines = [
        f"Section {data['section']}: {data['seconds'] / 60:.1f} minutes for this invocation; "
        f"{trials / 60:.1f} minutes of trials in all (over every invocation and worker).",
        "",
    ]
    optima = data.get("optima", {})
    if optima:
        lines += ["| brute-force optimum | theta | return (fresh episodes) |", "|---|---|---|"]
        for key, bf in optima.items():
            theta = ", ".join(f"{v:.3f}" for v in bf["theta"])
            lines.append(f"| {key} | ({theta}) | {bf['value']:.4f} ± {bf['value_se']:.4f} |")
        lines.append("")
    if experiments:
        lines += [
            "| experiment | optimiser | runs | trials | samples | recommended theta (mean ± sd) "
            "| return (mean ± sd) | best, worst run | trial minutes |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for key, e in experiments.items():
            recs = np.array([r["recommendation"] for r in e["runs"]])
            rets = np.array([r["estimated_return"] for r in e["runs"]])
            theta = "; ".join(_stats(recs[:, i]) for i in range(recs.shape[1]))
            cfg = e["config"]
            lines.append(
                f"| {key} | {cfg['optimiser']} | {len(rets)} | {cfg['trials']} | {cfg['samples']} "
                f"| {theta} | {_stats(rets)} | {rets.max():.3f}, {rets.min():.3f} "
                f"| {e.get('trial_seconds', e['seconds']) / 60:.1f} |"
            )
        lines.append("")
    for key in ("headline", "within"):
        if key in data:
            lines += [
                "| of 10 runs (36 + 64 trials) | within 5% of the optimum | within 10% |",
                "|---|---|---|",
            ]
            for name, w in data[key].items():
                label = f"c = {name}" if key == "within" else name
                lines.append(f"| {label} | {w['within_5']} | {w['within_10']} |")
            lines.append("")
    for key, title in (("table_4_2", "Table 4.2"), ("table_4_3", "Table 4.3")):
        if key in data:
            lines += [
                f"{title}: mean of the episodes per row",
                "",
                "| threshold | offset (deg) | N_taps | L_active (mm) | E_track (mm) | return |",
                "|---|---|---|---|---|---|",
            ]
            for r in data[key]:
                lines.append(
                    f"| {r['threshold']:g} | {r['offset']:g} | {r['taps']:.0f} | "
                    f"{r['active_length']:.0f} | {r['tracking_error']:.1f} | {r['return']:.3f} |"
                )
            lines.append("")
    if "table_4_4" in data:
        lines += ["| Table 4.4 | threshold | offset (deg) |", "|---|---|---|"]
        for name, t in data["table_4_4"].items():
            lines.append(f"| {name} | {t['threshold']:.2f} | {t['offset']:.2f} |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=("4.1", "4.2", "4.3"))
    parser.add_argument(
        "--render",
        action="store_true",
        help="print the section's tables from its results file and stop",
    )
    parser.add_argument("--workers", type=int, default=2, help="parallel learning runs")
    parser.add_argument("--out", default="runs/chapter4", help="trial logs (resumable)")
    parser.add_argument("--figures", default="docs/figures/chapter4", help="figures and numbers")
    parser.add_argument("--quick", action="store_true", help="tiny budgets, to test the pipeline")
    parser.add_argument(
        "--redraw",
        action="store_true",
        help="redraw every figure in --figures from its stored data and stop",
    )
    args = parser.parse_args()
    if args.section is None and not args.redraw:
        parser.error("--section is required (unless --redraw)")
    if args.quick:
        args.out = str(Path(args.out) / "quick")
        args.figures = str(Path(args.figures) / "quick")
    if args.render:
        print(render(Path(args.figures) / f"results-{args.section}.json"))
        return
    if args.redraw:
        for data in sorted(Path(args.figures).glob("4.*.json")):
            print(plots.redraw(data))
        return
    rep = Reproduction(args)
    try:
        {"4.1": section_4_1, "4.2": section_4_2, "4.3": section_4_3}[args.section](rep)
    finally:
        rep.close()


if __name__ == "__main__":
    main()
