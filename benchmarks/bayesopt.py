"""Time Bayesian optimisation: whole runs and the cost of one step as the data grow (issue 17).

    python benchmarks/bayesopt.py                          # 36 + 64 trials, Branin, EI, 3 seeds
    python benchmarks/bayesopt.py --trials 500 --function curvature --acquisitions ucb --repeats 1
    python benchmarks/bayesopt.py --curve --plot docs/figures/benchmarks/bayesopt_step_cost.png
    python benchmarks/bayesopt.py --configs default botorch   # against optimize_acqf

Each run is ``optimise(f, BayesOpt(...), trials=N, seed=seed)`` with 36
stratified initial trials, then one refit and one acquisition search per
trial, plus ``recommend()`` (the posterior-mean argmax) after every trial.
Configurations:

- ``default``: ``BayesOpt`` as the registry builds it (every step refits,
  DIRECT with 500 d closed-form evaluations, 5 polished mean starts): the
  reference every other figure is divided by, in the same invocation;
- ``fast``: :func:`fast_options`, the same parts with a lighter schedule: refit the
  hyperparameters when the data have grown by 5% (``GPSurrogate(refit_growth=0.05)``),
  DIRECT with 150 d evaluations, batched (one posterior call per DIRECT iteration,
  ``Direct(batched=True)``) and no L-BFGS-B polish of its point, 2 polished
  starts for the posterior-mean maximum;
- ``botorch``: ``optimiser="botorch"`` (BoTorch's ``optimize_acqf``, 4 restarts
  from 128 raw samples), the plain BoTorch loop.

CPU time (``time.process_time``) is printed beside the wall time: on a
shared machine it is the figure other processes disturb least. ``--curve``
times one step (warm refit + recommend + ask) after ``n`` = 100 ... 1,000
observations of Branin at uniform random points, for ``default`` and ``fast``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

import numpy as np
import torch

from activetouch.search import BayesOpt, Bounds, benchmark, optimise
from activetouch.search.acquisition_optimiser import Direct
from activetouch.search.surrogate import GPSurrogate


def fast_options(dim: int, kernel: str = "se") -> dict[str, Any]:
    """The ``fast`` configuration's parts for ``dim`` parameters."""
    return {
        "surrogate": GPSurrogate(kernel, refit_growth=0.05),
        "optimiser": Direct(maxfun=150 * dim, mean_starts=2, polish=False, batched=True),
    }


CONFIGS = ("default", "fast", "botorch")
CURVE = (100, 200, 400, 700, 1000)


def make(config: str, bounds: Bounds, acquisition: str, kernel: str, n_init: int, seed: int):
    if config == "fast":
        return BayesOpt(
            bounds,
            acquisition=acquisition,
            n_init=n_init,
            rng=seed,
            **fast_options(bounds.dim, kernel),
        )
    optimiser = "botorch" if config == "botorch" else "direct"
    return BayesOpt(
        bounds, acquisition=acquisition, optimiser=optimiser, kernel=kernel, n_init=n_init, rng=seed
    )


def objective(name: str):
    """A benchmark function, or (``curvature``) chapter 4's task at c = 0.1, and its scorer."""
    if name != "curvature":
        f = benchmark(name)
        return f, f.bounds, lambda theta: f"{f.residual_error(theta):.4f}"
    from activetouch.experiments import TaskSpec
    from activetouch.experiments.brute_force import grid_returns

    task = TaskSpec("curvature", {"c": 0.1}).task

    def expected_return(theta: np.ndarray) -> str:
        returns = grid_returns(task, theta[None, :], 5000, np.random.default_rng(7))[0]
        return f"return {returns.mean():.3f}"

    return task.objective, Bounds(*task.param_bounds), expected_return


def warm_up(f, bounds: Bounds) -> None:
    """A short run first, so that no timed run pays for the imports (torch, BoTorch, SymPy)."""
    for config in ("default", "botorch"):
        optimise(f, make(config, bounds, "ei", "se", 3, 0), trials=5, seed=0)


def runs(args) -> None:
    f, bounds, score = objective(args.function)
    warm_up(f, bounds)
    columns = [
        "config",
        "acquisition",
        "wall s (median)",
        "CPU s (median)",
        "CPU / default",
        "in ask s",
        "in tell + recommend s",
        "residual error or return (median)",
    ]
    print("| " + " | ".join(columns) + " |")
    print("|---" * len(columns) + "|")
    for acquisition in args.acquisitions:
        reference = None
        for config in args.configs:
            walls, cpus, asks, tells, errors = [], [], [], [], []
            for seed in range(args.repeats):
                bo = make(config, bounds, acquisition, args.kernel, args.n_init, seed)
                start, cpu = time.perf_counter(), time.process_time()
                result = optimise(f, bo, trials=args.trials, seed=seed)
                walls.append(time.perf_counter() - start)
                cpus.append(time.process_time() - cpu)
                asks.append(result.timing[:, 0].sum())
                tells.append(result.timing[:, 2].sum())
                errors.append(score(result.recommendation))
            cpu = float(np.median(cpus))
            reference = cpu if reference is None else reference
            cells = [
                config,
                acquisition,
                f"{np.median(walls):.2f}",
                f"{cpu:.2f}",
                f"{cpu / reference:.2f}",
                f"{np.median(asks):.2f}",
                f"{np.median(tells):.2f}",
                sorted(errors)[len(errors) // 2],
            ]
            print("| " + " | ".join(cells) + " |", flush=True)


def step_cost(config: str, n: int, acquisition: str, repeats: int) -> tuple[float, float, float]:
    """Median CPU seconds of (refit + recommend, ask) for one step after ``n`` observations."""
    f = benchmark("branin")
    rng = np.random.default_rng(n)
    bo = make(config, f.bounds, acquisition, "se", 2, 0)
    x = f.bounds.from_unit(rng.random((n, 2)))
    bo.tell(x, np.array([f(t, rng) for t in x]))
    bo.recommend()  # the first fit starts from the priors; a run's steps start warm
    recs, asks = [], []
    for _ in range(repeats):
        t = bo.ask()
        bo.tell(t, np.array([f(t[0], rng)]))
        cpu = time.process_time()
        bo.recommend()
        mid = time.process_time()
        bo.ask()
        asks.append(time.process_time() - mid)
        recs.append(mid - cpu)
    rec, ask = float(np.median(recs)), float(np.median(asks))
    return rec + ask, rec, ask


def curve(args) -> None:
    f = benchmark("branin")
    warm_up(f, f.bounds)
    rows = []
    print(
        "| observations | default step CPU s (refit + recommend, ask) "
        "| fast step CPU s (fits amortised) | fast / default |"
    )
    print("|---|---|---|---|")
    for n in args.curve_sizes:
        d = step_cost("default", n, args.acquisitions[0], args.repeats)
        # the fast schedule refits one step in 0.05 n: its mean step cost counts that share
        fast = [step_cost("fast", n, args.acquisitions[0], args.repeats)]
        fit_share = 1.0 / max(1.0, 0.05 * n)
        f_total = fast[0][0] + fit_share * max(0.0, d[1] - fast[0][1])
        rows.append((n, d[0], d[1], d[2], f_total))
        print(
            f"| {n} | {d[0]:.3f} ({d[1]:.3f}, {d[2]:.3f}) | {f_total:.3f} | {f_total / d[0]:.2f} |",
            flush=True,
        )
    if args.plot:
        plot(rows, args.plot, args.note)


def plot(rows, path: str, note: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r[0] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.loglog(n, [r[1] for r in rows], "o-", color="tab:blue", label="default: one step")
    ax.loglog(n, [r[2] for r in rows], "s--", color="tab:green", label="default: refit + recommend")
    ax.loglog(n, [r[3] for r in rows], "^--", color="tab:orange", label="default: ask (DIRECT)")
    ax.loglog(
        n, [r[4] for r in rows], "D-", color="tab:red", label="fast: one step (fits amortised)"
    )
    ax.loglog(n, (n / n[0]) ** 2 * rows[0][3], ":", color="grey", label="quadratic in n")
    ax.loglog(n, (n / n[0]) ** 3 * rows[0][2], "-.", color="grey", label="cubic in n")
    ax.set_xlabel("observations n (trials so far)")
    ax.set_ylabel("CPU time per step (s, median)")
    ax.set_title("Bayesian optimisation step cost, 2-D Branin, EI, SE kernel", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.text(0.01, 0.01, note, fontsize=7, color="grey")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--function", default="branin", help="a benchmark function or curvature")
    parser.add_argument("--acquisitions", nargs="+", default=["ei"])
    parser.add_argument("--configs", nargs="+", choices=CONFIGS, default=["default", "fast"])
    parser.add_argument("--kernel", default="se", help="se, matern52, nn")
    parser.add_argument("--repeats", type=int, default=3, help="runs (seeds 0..) or timed steps")
    parser.add_argument("--n-init", type=int, default=36)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--curve", action="store_true", help="time one step at 100-1,000 points")
    parser.add_argument("--curve-sizes", nargs="+", type=int, default=list(CURVE))
    parser.add_argument("--plot", help="write the cost curve's plot here (with --curve)")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    args.note = (
        f"{platform.machine()}, {os.cpu_count()} cores, load {load:.1f}, "
        f"torch {torch.__version__}, {time.strftime('%Y-%m-%d')}"
    )
    what = (
        "one step of Branin, EI, after n random points"
        if args.curve
        else f"{args.function}, {args.n_init} + {args.trials - args.n_init} trials"
    )
    print(f"{args.note}; BayesOpt runs torch and BLAS on 1 thread; {what}\n")
    if args.curve:
        curve(args)
    else:
        runs(args)


if __name__ == "__main__":
    main()
