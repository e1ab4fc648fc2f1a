"""The optimiser comparison of dissertation appendix A (tables A.2-A.6, figures A.4-A.5).

Every optimiser is run on the paraboloid, Branin-Hoo and Ackley benchmarks
(noise-free) and on the paraboloid with zero-mean Gaussian noise of sd 0.1
and 1.0, ``runs`` times each. Stochastic optimisers get 500 trials; the
Bayesian optimisers get 16 stratified initial samples followed by 100
optimisation trials, as in section A.1 ("16 initial samples ... followed by
100 optimisation samples/trials"). Run ``r`` uses seed ``r`` for the
optimiser, for the episodes' noise and for the random start ``x0`` (uniform
in the box) of the stochastic methods.

The metrics are those of the dissertation, taken at the optimiser's
recommendation after the last trial and on the noise-free function:
the residual error (distance to the nearest global optimum) and the
performance shortfall ``f* - f(theta)`` (>= 0). The dissertation's tables
mix signs (A.2-A.3 report ``f(theta) - f*``, A.5-A.6 the reverse), its
Branin-Hoo shortfalls of -0.796 are ``2 x (-0.398)`` (measured against
+0.398 instead of -0.398), and its noisy Bayesian shortfalls are those of
the best noisy sample so far; here every shortfall is ``f* - f`` at the
recommendation. Computation time is the wall time of 100 trials (ask,
evaluation and tell) on the noise-free Ackley function (table A.4).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.search.benchmarks import Noisy, benchmark
from activetouch.search.loop import optimise
from activetouch.search.registry import check_optimiser_name, make_optimiser

#: The stochastic optimisers of tables A.2 and A.5 (plus two the appendix did not tabulate).
STOCHASTIC = ("ce", "xnes", "snes", "xges2", "sges2", "reinforce", "sges", "cmaes")
#: The Bayesian optimisers of tables A.3 and A.6 (plus GP-UCB).
BAYESIAN = ("bayes-pi", "bayes-ei", "bayes-ucb", "bayes-gp-ucb")
#: Optimisers the dissertation did not report in appendix A.
EXTRA = ("sges", "cmaes", "bayes-gp-ucb")
FUNCTIONS = ("paraboloid", "branin", "ackley")
NOISE_LEVELS = (0.1, 1.0)
_COLOURS = {
    "ce": "tab:red",
    "xnes": "tab:blue",
    "snes": "tab:green",
    "xges2": "tab:purple",
    "sges2": "tab:orange",
    "reinforce": "tab:brown",
    "sges": "tab:gray",
    "cmaes": "tab:olive",
    "bayes-pi": "tab:cyan",
    "bayes-ei": "tab:pink",
    "bayes-ucb": "black",
    "bayes-gp-ucb": "goldenrod",
}
#: Trials at which the learning curves are kept (log-spaced, plus the last).
_CURVE_POINTS = 60

# The dissertation's figures: (residual error, performance shortfall) as printed.
DISSERTATION_A2 = {
    "ce": {"paraboloid": (0.000, 0.000), "branin": (0.000, -0.796), "ackley": (0.000, 0.000)},
    "xnes": {"paraboloid": (0.000, 0.000), "branin": (0.000, -0.796), "ackley": (0.000, 0.000)},
    "snes": {"paraboloid": (0.000, 0.000), "branin": (0.000, -0.796), "ackley": (0.000, 0.000)},
    "xges2": {"paraboloid": (0.001, 0.000), "branin": (0.000, -0.402), "ackley": (0.000, -0.004)},
    "sges2": {"paraboloid": (0.001, 0.000), "branin": (0.000, -0.402), "ackley": (0.001, -0.004)},
    "reinforce": {"paraboloid": (0.377, -0.461), "branin": None, "ackley": (0.217, -0.611)},
}
DISSERTATION_A3 = {
    "bayes-pi": {
        "paraboloid": (0.007, 0.000),
        "branin": (0.036, -0.797),
        "ackley": (0.011, -0.034),
    },
    "bayes-ei": {
        "paraboloid": (0.006, 0.000),
        "branin": (0.169, -0.835),
        "ackley": (0.011, -0.034),
    },
    "bayes-ucb": {
        "paraboloid": (0.007, 0.000),
        "branin": (1.438, -0.878),
        "ackley": (0.110, -0.606),
    },
}
# Seconds per 100 trials on Ackley (MATLAB) and samples per trial.
DISSERTATION_A4 = {
    "ce": (6.47e-02, 100),
    "xnes": (7.03e-02, 6),
    "snes": (2.69e-02, 6),
    "xges2": (4.79e-02, 1),
    "sges2": (2.72e-02, 1),
    "reinforce": (1.59e-02, 1),
    "bayes-pi": (7.99e01, 1),
    "bayes-ei": (6.94e01, 1),
    "bayes-ucb": (7.32e01, 1),
}
# Paraboloid, keyed by noise sd.
DISSERTATION_A5 = {
    "ce": {0.0: (0.000, 0.000), 0.1: (0.027, 0.001), 1.0: (0.130, 0.122)},
    "xnes": {0.0: (0.000, 0.000), 0.1: (0.080, 0.050), 1.0: (0.271, 0.421)},
    "snes": {0.0: (0.000, 0.000), 0.1: (0.104, 0.028), 1.0: (0.153, 0.179)},
    "xges2": {0.0: (0.001, 0.000), 0.1: (0.074, 0.094), 1.0: (0.102, 0.446)},
    "sges2": {0.0: (0.001, 0.001), 0.1: (0.053, 0.141), 1.0: (0.217, 0.291)},
    "reinforce": {0.0: (0.377, 0.502), 0.1: (0.368, 0.487), 1.0: (0.193, 0.707)},
}
DISSERTATION_A6 = {
    "ce": {0.0: (0.000, 0.000), 0.1: (0.026, 0.002), 1.0: (0.071, -0.008)},
    "xnes": {0.0: (0.000, 0.000), 0.1: (0.111, 0.006), 1.0: (0.314, -0.249)},
    "snes": {0.0: (0.000, 0.000), 0.1: (0.131, 0.002), 1.0: (0.016, -0.034)},
    "bayes-pi": {0.0: (0.007, 0.000), 0.1: (0.057, 0.226), 1.0: (0.066, 2.704)},
    "bayes-ei": {0.0: (0.006, 0.000), 0.1: (0.057, 0.285), 1.0: (0.153, 4.194)},
    "bayes-ucb": {0.0: (0.007, 0.000), 0.1: (0.033, 0.201), 1.0: (0.067, 2.019)},
}


@dataclass(frozen=True)
class Case:
    """One cell of the study: an optimiser on a (possibly noisy) benchmark."""

    optimiser: str
    function: str
    noise: float = 0.0

    @property
    def bayesian(self) -> bool:
        return self.optimiser.startswith("bayes")


@dataclass(frozen=True)
class Budget:
    """Trials per run: ``stochastic`` for the stochastic methods, ``bo_init + bo_trials`` for BO."""

    stochastic: int = 500
    bo_init: int = 16
    bo_trials: int = 100

    def trials(self, case: Case) -> int:
        return self.bo_init + self.bo_trials if case.bayesian else self.stochastic


def default_cases(
    optimisers: Sequence[str] = STOCHASTIC + BAYESIAN,
    functions: Sequence[str] = FUNCTIONS,
    noise: Sequence[float] = NOISE_LEVELS,
) -> list[Case]:
    """Every optimiser on every function noise-free, and on the noisy paraboloid."""
    for name in optimisers:
        check_optimiser_name(name)
    cases = [Case(o, f) for o in optimisers for f in functions]
    if "paraboloid" in functions:
        cases += [Case(o, "paraboloid", float(sd)) for o in optimisers for sd in noise if sd > 0]
    return cases


def run_case(case: Case, run: int, budget: Budget = Budget()) -> dict[str, Any]:
    """One run of one case: final metrics, timing and the learning curve."""
    f = benchmark(case.function)
    objective = Noisy(f, case.noise) if case.noise > 0 else f
    options: dict[str, Any] = {}
    if case.bayesian:
        options["n_init"] = budget.bo_init
    elif case.optimiser != "reinforce":
        options["x0"] = np.random.default_rng([run, 99]).uniform(f.bounds.low, f.bounds.high)
    opt = make_optimiser(case.optimiser, f.bounds, rng=run, **options)
    trials = budget.trials(case)
    start = time.perf_counter()
    result = optimise(objective, opt, trials=trials, seed=run)
    seconds = time.perf_counter() - start
    errors = np.array([f.residual_error(r) for r in result.recommendations])
    shortfalls = f.optimum - f.value(result.recommendations)
    keep = _curve_index(trials)
    return {
        "case": asdict(case),
        "run": run,
        "trials": trials,
        "bo_init": budget.bo_init if case.bayesian else 0,
        "popsize": opt.popsize,
        "residual_error": float(errors[-1]),
        "shortfall": float(shortfalls[-1]),
        "seconds": seconds,
        "seconds_per_100_trials": 100.0 * seconds / trials,
        "curve_trials": (keep + 1).tolist(),
        "curve_error": errors[keep].tolist(),
        "curve_shortfall": shortfalls[keep].tolist(),
    }


def _curve_index(trials: int) -> np.ndarray:
    return np.unique(np.geomspace(1, trials, _CURVE_POINTS).round().astype(int)) - 1


def _task(args: tuple[Case, int, Budget]) -> dict[str, Any]:
    return run_case(*args)


def run_study(
    cases: Iterable[Case],
    runs: int = 10,
    budget: Budget = Budget(),
    jobs: int = 1,
    report: Callable[[dict[str, Any], int, int], None] | None = None,
    bo_runs: int | None = None,
    checkpoint: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Run every case ``runs`` times (Bayesian ones ``bo_runs`` times, default ``runs``)
    on ``jobs`` processes; one result dict per run.

    ``report(result, done, total)`` is called as each run finishes. With
    ``checkpoint`` (a JSON-lines file), every finished run is appended to it
    and runs already there (same case, seed and budget) are not repeated, so
    an interrupted study continues where it stopped.
    """
    bo_runs = runs if bo_runs is None else bo_runs
    tasks = [(c, r, budget) for c in cases for r in range(bo_runs if c.bayesian else runs)]
    done = _load_checkpoint(checkpoint, {_key(*t) for t in tasks})
    tasks = [t for t in tasks if _key(*t) not in done]
    # The quick stochastic runs first, then the Bayesian ones a seed at a time, so a
    # study stopped early (see ``checkpoint``) holds whole rounds of runs.
    tasks.sort(key=lambda t: (t[0].bayesian, t[1]))
    results = list(done.values())
    total = len(results) + len(tasks)
    sink = None
    if checkpoint is not None:
        path = Path(checkpoint)
        torn = path.exists() and not path.read_bytes().endswith(b"\n") and path.stat().st_size
        sink = open(path, "a", encoding="utf-8")
        if torn:
            sink.write("\n")  # a run torn by a kill stays an ignored line of its own

    def finished(result: dict[str, Any]) -> None:
        results.append(result)
        if sink is not None:
            sink.write(json.dumps(result) + "\n")
            sink.flush()
        if report:
            report(result, len(results), total)

    try:
        if jobs <= 1:
            for task in tasks:
                finished(_task(task))
        else:
            with ProcessPoolExecutor(jobs) as pool:
                for future in as_completed([pool.submit(_task, t) for t in tasks]):
                    finished(future.result())
    finally:
        if sink is not None:
            sink.close()
    results.sort(key=lambda r: (tuple(r["case"].values()), r["run"]))
    return results


def _key(case: Case, run: int, budget: Budget) -> tuple:
    return (case, run, budget.trials(case), budget.bo_init if case.bayesian else 0)


def _load_checkpoint(path: str | Path | None, wanted: set[tuple]) -> dict[tuple, dict[str, Any]]:
    """The runs of a checkpoint file that the study still wants (a torn last line is dropped)."""
    if path is None or not Path(path).exists():
        return {}
    found = {}
    for line in Path(path).read_text().splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        key = (Case(**r["case"]), r["run"], r["trials"], r["bo_init"])
        if key in wanted:
            found[key] = r
    return found


def summarise(results: Sequence[dict[str, Any]]) -> dict[Case, dict[str, Any]]:
    """Mean and sd over runs of each case's metrics, and its median learning curve."""
    groups: dict[Case, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault(Case(**r["case"]), []).append(r)
    out = {}
    for case, rs in groups.items():
        err = np.array([r["residual_error"] for r in rs])
        short = np.array([r["shortfall"] for r in rs])
        secs = np.array([r["seconds_per_100_trials"] for r in rs])
        curves = np.array([r["curve_error"] for r in rs])
        out[case] = {
            "runs": len(rs),
            "trials": rs[0]["trials"],
            "bo_init": rs[0]["bo_init"],
            "popsize": rs[0]["popsize"],
            "error_mean": float(err.mean()),
            "error_sd": float(err.std(ddof=1)) if len(rs) > 1 else 0.0,
            "shortfall_mean": float(short.mean()),
            "shortfall_sd": float(short.std(ddof=1)) if len(rs) > 1 else 0.0,
            "seconds_per_100_trials": float(np.median(secs)),
            "curve_trials": rs[0]["curve_trials"],
            "curve_error_median": np.median(curves, axis=0).tolist(),
            "curve_error_q25": np.quantile(curves, 0.25, axis=0).tolist(),
            "curve_error_q75": np.quantile(curves, 0.75, axis=0).tolist(),
        }
    return out


def _fmt(mean: float, sd: float) -> str:
    return f"{mean:.3f} ± {sd:.3f}"


def _ref(value: tuple[float, float] | None) -> str:
    return "n/a" if value is None else f"{value[0]:.3f} / {value[1]:.3f}"


def _label(name: str) -> str:
    return f"{name} (†)" if name in EXTRA else name


def tables_markdown(summary: dict[Case, dict[str, Any]]) -> str:
    """Tables A.2-A.6 as Markdown: ours (mean ± sd over runs) beside the dissertation's."""
    order = {name: k for k, name in enumerate(STOCHASTIC + BAYESIAN)}
    names = sorted({c.optimiser for c in summary}, key=lambda n: (order.get(n, len(order)), n))
    stochastic = [n for n in names if not n.startswith("bayes")]
    bayesian = [n for n in names if n.startswith("bayes")]
    runs = sorted({s["runs"] for s in summary.values()})
    n_st = max((s["trials"] for c, s in summary.items() if not c.bayesian), default=0)
    n_bo = max((s["trials"] for c, s in summary.items() if c.bayesian), default=0)
    bo_init = max((s["bo_init"] for c, s in summary.items() if c.bayesian), default=0)
    bo_budget = f"{bo_init} + {n_bo - bo_init} trials"
    parts = [
        f"Mean ± sd over {' or '.join(map(str, runs))} runs (see the table titles); "
        "*diss.* = the dissertation's residual error / "
        "shortfall as printed (signs as printed; see the notes). (†) = not in the "
        "dissertation's tables.\n"
    ]

    def table(title: str, rows: list[str], columns: list[tuple], ref: dict[str, Any]) -> None:
        """``columns``: (label, case function, case noise, key into ``ref[name]``)."""
        head = " | ".join(f"{c[0]} resid. error | {c[0]} shortfall | {c[0]} diss." for c in columns)
        lines = [f"### {title}\n", f"| optimiser | {head} |", "|---" * (1 + 3 * len(columns)) + "|"]
        for name in rows:
            cells = []
            for _, fn, sd, key in columns:
                s = summary.get(Case(name, fn, sd))
                if s is None:
                    cells += ["", "", ""]
                    continue
                cells += [
                    _fmt(s["error_mean"], s["error_sd"]),
                    _fmt(s["shortfall_mean"], s["shortfall_sd"]),
                    _ref(ref[name][key]) if name in ref else "",
                ]
            lines.append(f"| {_label(name)} | " + " | ".join(cells) + " |")
        parts.append("\n".join(lines) + "\n")

    def runs_of(rows: list[str]) -> str:
        counts = sorted({s["runs"] for c, s in summary.items() if c.optimiser in rows})
        return f", {' or '.join(map(str, counts))} runs" if counts else ""

    by_function = [(fn, fn, 0.0, fn) for fn in FUNCTIONS]
    by_noise = [(f"sd {sd:g}", "paraboloid", sd, sd) for sd in (0.0, *NOISE_LEVELS)]
    population = [n for n in ("ce", "xnes", "snes") if n in names]
    table(
        f"Table A.2: stochastic optimisers, {n_st} trials, noise-free{runs_of(stochastic)}",
        stochastic,
        by_function,
        DISSERTATION_A2,
    )
    table(
        f"Table A.3: Bayesian optimisers, {bo_budget}, noise-free{runs_of(bayesian)} "
        f"(population methods at {n_st} trials for reference)",
        bayesian + population,
        by_function,
        {**DISSERTATION_A3, **{n: DISSERTATION_A2[n] for n in population}},
    )
    lines = [
        "### Table A.4: wall time of 100 trials on Ackley (ask + evaluate + tell)\n",
        "| optimiser | seconds per 100 trials | samples per trial | diss. (MATLAB) seconds |",
        "|---|---|---|---|",
    ]
    for name in names:
        s = summary.get(Case(name, "ackley"))
        if s is None:
            continue
        ref = DISSERTATION_A4.get(name)
        lines.append(
            f"| {_label(name)} | {s['seconds_per_100_trials']:.3g} | {s['popsize']} | "
            + (f"{ref[0]:.3g} |" if ref else " |")
        )
    parts.append("\n".join(lines) + "\n")
    table(
        f"Table A.5: stochastic optimisers on the noisy paraboloid, {n_st} trials"
        f"{runs_of(stochastic)}",
        stochastic,
        by_noise,
        DISSERTATION_A5,
    )
    table(
        f"Table A.6: Bayesian optimisers on the noisy paraboloid, {bo_budget}{runs_of(bayesian)} "
        f"(population methods at {n_st} trials for reference)",
        bayesian + population,
        by_noise,
        DISSERTATION_A6,
    )
    return "\n".join(parts)


def plot_curves(summary: dict[Case, dict[str, Any]], path: str | Path) -> None:
    """Write :func:`curves_figure` of ``summary`` as a PNG at ``path``."""
    from activetouch.experiments import plot_style as style

    style.save(curves_figure(summary), path)


def curves_figure(summary: dict[Case, dict[str, Any]]):
    """Figures A.4 and A.5 in one: median residual error of the recommendation per trial.

    One column per benchmark (and noise level); the top row holds the
    stochastic optimisers, the bottom row (drawn when the summary has a
    Bayesian optimiser) the Bayesian ones with the population methods
    dotted for reference.
    """
    from activetouch.experiments import plot_style as style

    plt = style.pyplot()
    panels = [(fn, 0.0) for fn in FUNCTIONS] + [("paraboloid", sd) for sd in NOISE_LEVELS]
    panels = [p for p in panels if any((c.function, c.noise) == p for c in summary)]
    bo_trials = max((s["trials"] for c, s in summary.items() if c.bayesian), default=0)
    rows = [False, True] if bo_trials else [False]
    fig, axes = plt.subplots(
        len(rows), len(panels), figsize=(4.2 * len(panels), 4.0 * len(rows)), squeeze=False
    )
    order = {name: k for k, name in enumerate(STOCHASTIC + BAYESIAN)}
    cases = sorted(summary, key=lambda c: order.get(c.optimiser, len(order)))
    for col, (fn, sd) in enumerate(panels):
        for row, bayes in enumerate(rows):
            ax = axes[row, col]
            for case in cases:
                s = summary[case]
                if (case.function, case.noise) != (fn, sd):
                    continue
                reference = case.optimiser in ("ce", "xnes", "snes")
                if case.bayesian != bayes and not (bayes and reference):
                    continue
                t = np.array(s["curve_trials"])
                if bayes and reference:
                    keep = t <= bo_trials
                    line = {"ls": ":", "lw": 1.2}
                else:
                    keep = np.ones(t.size, bool)
                    line = {"lw": 1.8}
                # Exact hits (error 0) would vanish from a log axis.
                med = np.maximum(np.array(s["curve_error_median"])[keep], 1e-9)
                ax.plot(
                    t[keep],
                    med,
                    label=case.optimiser + (" (reference)" if bayes and reference else ""),
                    color=_COLOURS.get(case.optimiser, "k"),
                    **line,
                )
                ax.fill_between(
                    t[keep],
                    np.maximum(np.array(s["curve_error_q25"])[keep], 1e-9),
                    np.array(s["curve_error_q75"])[keep],
                    color=_COLOURS.get(case.optimiser, "k"),
                    alpha=0.12,
                    lw=0,
                )
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlim(left=1)
            ax.set_ylim(1e-8, 20)
            ax.grid(True, which="major", alpha=0.3)
            title = fn if sd == 0 else f"{fn}, noise sd {sd:g}"
            ax.set_title(f"{title}: {'Bayesian' if bayes else 'stochastic'}", fontsize=10)
            ax.set_xlabel("trial (log scale)")
            if col == 0:
                ax.set_ylabel("distance of the recommendation\nto the nearest optimum")
    for row in range(len(rows)):
        style.legend_outside(axes[row, -1], sources=axes[row])
    fig.suptitle(
        "Appendix A: median (IQR shaded) distance to the nearest optimum"
        + ("\n(dotted: population methods, for reference)" if bo_trials else ""),
        fontsize=11,
    )
    fig.tight_layout()
    return fig


def load_summary(path: str | Path) -> dict[Case, dict[str, Any]]:
    """The summary saved by :func:`save` (``<stem>.json``), to redraw tables and plots."""
    data = json.loads(Path(path).read_text())
    return {
        Case(**item["case"]): {k: v for k, v in item.items() if k != "case"}
        for item in data["summary"]
    }


def save(
    results: Sequence[dict[str, Any]], directory: str | Path, stem: str = "appendix_a"
) -> dict[str, Path]:
    """Write ``<stem>.json`` (per-run metrics and the summary, median curves included)
    into ``directory``, then :func:`render` it there."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary = summarise(results)
    runs = [{k: v for k, v in r.items() if not k.startswith("curve")} for r in results]
    data = {
        "runs": runs,
        "summary": [{"case": asdict(c), **s} for c, s in summary.items()],
    }
    path = directory / f"{stem}.json"
    path.write_text(json.dumps(data, indent=1) + "\n")
    return {"json": path, **render(summary, directory, stem)}


def render(
    summary: dict[Case, dict[str, Any]], directory: str | Path, stem: str = "appendix_a"
) -> dict[str, Path]:
    """Write ``<stem>.csv``, the tables (``<stem>_tables.md``) and the plot (``<stem>.png``)."""
    directory = Path(directory)
    paths = {
        "csv": directory / f"{stem}.csv",
        "tables": directory / f"{stem}_tables.md",
        "plot": directory / f"{stem}.png",
    }
    header = "optimiser,function,noise_sd,runs,trials,popsize,residual_error_mean,"
    header += "residual_error_sd,shortfall_mean,shortfall_sd,seconds_per_100_trials\n"
    rows = [
        f"{c.optimiser},{c.function},{c.noise:g},{s['runs']},{s['trials']},{s['popsize']},"
        f"{s['error_mean']:.6g},{s['error_sd']:.6g},{s['shortfall_mean']:.6g},"
        f"{s['shortfall_sd']:.6g},{s['seconds_per_100_trials']:.6g}\n"
        for c, s in summary.items()
    ]
    paths["csv"].write_text(header + "".join(rows))
    paths["tables"].write_text(tables_markdown(summary))
    plot_curves(summary, paths["plot"])
    return paths
