"""Cost curves as work grows (issue 17, part 5): episodes and learning runs.

Run by hand (the figures of docs/benchmarks.md):
  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/cost_curves.py episodes \
      --plot docs/figures/benchmarks/episode_cost.png
  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/cost_curves.py learning \
      --plot docs/figures/benchmarks/learning_workers.png

``episodes``: curvature episodes/s of the vectorised engine (``FocalEngine``)
against the filter's grid size (the same recordings with "where" cells of
0.1-1.6 mm: 125-2,000 cells) and against taps per episode (the step limit
1-50 with a threshold of 1, so every episode runs to the limit), each beside
the previous engine (``FocalEngine.run(reference=True)``) on the same draws,
as a ratio. (The particle filter's curve against particles is
``benchmarks/particle.py --curve``.)

``learning``: the wall time of one ``learn`` call (several independent runs)
in one process, on a 2-process ``WorkerPool`` (``activetouch learn
--workers 2``) and on a 2-worker Dask ``LocalCluster`` (``--scheduler``),
the measured parallel efficiency at 2 workers, and a many-worker model: the
measured per-run times of the one-process call dealt to W workers in
submission order (each run to the first free worker), plus the call's
measured fixed cost and the parallel calls' measured start-up (workers
spawned, imports, the task built in each).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from activetouch.tasks.focal_batch import EpisodeDraws
from activetouch.tasks.perception import CurvatureTask, FocalPerceptionTask


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def machine_note() -> str:
    return (
        f"{platform.machine()}, {os.cpu_count()} shared cores, load average "
        f"{os.getloadavg()[0]:.1f}, OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}"
    )


def engine_pair(task: FocalPerceptionTask, thetas: np.ndarray, max_steps: int, seed: int):
    """(episodes/s, reference episodes/s, mean taps, identical) on the same draws."""
    engine, n = task.engine, len(thetas)
    thr, foc = task.family.engine_parameters(thetas)
    draws = EpisodeDraws.sample(engine.world, n, max_steps, np.random.default_rng(seed))
    engine.run(thr[:500], foc[:500], max_steps=max_steps, draws=_head(draws, 500))  # warm up
    ref, t_ref = timed(
        lambda: engine.run(thr, foc, max_steps=max_steps, draws=draws, reference=True)
    )
    new, t_new = timed(lambda: engine.run(thr, foc, max_steps=max_steps, draws=draws))
    same = np.array_equal(new.taps, ref.taps) and np.array_equal(new.decision, ref.decision)
    return n / t_new, n / t_ref, float(new.taps.mean()), same


def _head(draws: EpisodeDraws, m: int) -> EpisodeDraws:
    return EpisodeDraws(draws.classes[:m], draws.starts[:m], draws.uniforms[:m])


def episode_curves(episodes: int) -> tuple[list, list]:
    base = CurvatureTask(c=0.1)
    lo, hi = base.param_bounds
    spread = lo + (hi - lo) * np.random.default_rng(0).random((episodes, 2))
    grid = []
    for spacing in (1.6, 0.8, 0.4, 0.2, 0.1):
        task = FocalPerceptionTask(
            base.data, "position", "object", spacing, 0.1, (0.01, 0.999), (-40.0, 0.0)
        )
        rate, ref, taps, same = engine_pair(task, spread, task.max_steps, 1)
        grid.append((task.n_cells, rate, ref, taps, same))
        print(
            f"grid {task.grid_shape[0]} x {task.grid_shape[1]} = {task.n_cells} cells: "
            f"{rate:,.0f} episodes/s (reference {ref:,.0f}, x{rate / ref:.1f}; "
            f"{taps:.1f} taps/episode; identical: {same})",
            flush=True,
        )
    steps = []
    for max_steps in (1, 2, 5, 10, 20, 50):
        # threshold 1: every episode runs to the step limit (a posterior of exactly 1 aside)
        thetas = np.c_[np.ones(episodes), spread[:, 1]]
        n = max(2000, episodes * 2 // max_steps)  # about the same work per point
        rate, ref, taps, same = engine_pair(base, np.resize(thetas, (n, 2)), max_steps, 2)
        steps.append((taps, rate, ref, same))
        print(
            f"step limit {max_steps}: {rate:,.0f} episodes/s (reference {ref:,.0f}, "
            f"x{rate / ref:.1f}; {taps:.2f} taps/episode; {rate * taps:,.0f} episode-taps/s; "
            f"identical: {same})",
            flush=True,
        )
    return grid, steps


def plot_episodes(grid: list, steps: list, path: str, note: str) -> None:
    from activetouch.experiments.plot_style import legend_below, pyplot

    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.8))
    cells = [g[0] for g in grid]
    a.loglog(cells, [g[1] for g in grid], "o-", color="tab:blue", label="engine (streamed slots)")
    a.loglog(cells, [g[2] for g in grid], "v--", color="tab:red", label="reference engine")
    a.set_xlabel("grid cells (where x what)")
    a.set_ylabel("episodes/s")
    a.set_title("policies over the box, 50-tap limit", fontsize=10)
    taps = [s[0] for s in steps]
    b.loglog(taps, [s[1] for s in steps], "o-", color="tab:blue")
    b.loglog(taps, [s[2] for s in steps], "v--", color="tab:red")
    b.set_xlabel("taps per episode")
    b.set_ylabel("episodes/s")
    b.set_title("100 x 5 cells, every episode to its step limit", fontsize=10)
    from matplotlib.ticker import FuncFormatter, NullFormatter

    a.set_xticks(cells, [f"{c:,}" for c in cells])
    b.set_xticks([1, 2, 5, 10, 20, 50], ["1", "2", "5", "10", "20", "50"])
    for ax in (a, b):
        low, high = ax.get_ylim()
        ticks = [t for t in (1e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5) if low <= t <= high]
        ax.set_yticks(ticks)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Curvature replay episodes: cost against work", fontsize=11)
    legend_below(fig, a, ncol=2)
    fig.text(0.01, -0.09, note, fontsize=7, color="grey")
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")


def learning_curve(runs: int, trials: int) -> dict:
    from dask.distributed import Client, LocalCluster

    from activetouch.experiments.learning import learn
    from activetouch.experiments.task_spec import TaskSpec
    from activetouch.search.worker_pool import WorkerPool

    spec = TaskSpec("curvature", {"c": 0.1})
    kwargs = dict(trials=trials, init=8, runs=runs, evaluate=2000, progress=False)

    def one(executor) -> tuple[float, list[float], np.ndarray]:
        with tempfile.TemporaryDirectory() as out:
            s, wall = timed(lambda: learn(spec, "bayes-ucb", out, executor=executor, **kwargs))
        return wall, [r.wall_time for r in s.runs], s.returns()

    def show(times: list[float]) -> str:
        return ", ".join(f"{t:.1f}" for t in times)

    spec.task  # noqa: B018  (built once here, as a worker builds it once)
    serial, run_times, returns = one(None)
    fixed = serial - sum(run_times)
    print(f"one process: {serial:.1f} s (runs {show(run_times)} s; the rest {fixed:.1f} s)")
    pool = WorkerPool(2)
    try:
        pooled, pool_times, r_pool = one(pool)
    finally:
        pool.shutdown()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        with Client(cluster) as client:
            dasked, dask_times, r_dask = one(client.get_executor())
    same = np.array_equal(returns, r_pool) and np.array_equal(returns, r_dask)
    r = {
        "serial": serial,
        "pool": pooled,
        "dask": dasked,
        "run_times": run_times,
        "pool_times": pool_times,
        "dask_times": dask_times,
        "fixed": fixed,
        "same": same,
    }
    m = learning_model(r)
    for label, key in (("--workers 2", "pool"), ("--scheduler (LocalCluster, 2 workers)", "dask")):
        print(
            f"{label}: {r[key]:.1f} s, parallel efficiency {serial / (2 * r[key]):.2f} "
            f"(runs {show(r[key + '_times'])} s; a worker's first run {m['warm'][key]:.1f} s "
            f"longer; runs x{m['inflation'][key]:.2f} the one-process ones)"
        )
    print(
        f"identical summaries: {same}; model, dedicated cores: "
        + ", ".join(f"{w} workers {t:.1f} s" for w, t in m["model"].items())
        + f"; with the measured contention at 2 workers: {m['loaded']:.1f} s"
    )
    return r


def learning_model(r: dict, runs: int | None = None) -> dict:
    """The many-worker model of one ``learn`` call from its measured times (2 workers, 4+ runs).

    ``warm``: how much longer a worker's first run took than its later ones
    (spawning, imports, building the task); ``inflation``: the later runs'
    time against the one-process runs' (two processes sharing the cores);
    ``model[W]``: the fixed cost of the call + ``warm`` + the one-process runs
    dealt to W dedicated workers; ``loaded``: the same at 2 workers with the
    runs inflated as measured (to check the model against the measurement).
    With ``runs``, ``model`` is for a call of that many runs, the measured
    run times repeated in turn.
    """
    serial, w = np.asarray(r["run_times"]), 2
    warm, inflation = {}, {}
    for key in ("pool", "dask"):
        t = np.asarray(r[key + "_times"])
        warm[key] = float(t[:w].mean() - t[w:].mean())
        inflation[key] = float(t[w:].mean() / serial[w:].mean())
    start, slow = float(np.mean(list(warm.values()))), float(np.mean(list(inflation.values())))
    dealt = list(np.resize(serial, runs or serial.size))
    model = {
        k: r["fixed"] + (start if k > 1 else 0.0) + makespan(dealt, k) for k in (1, 2, 4, 8, 16)
    }
    loaded = r["fixed"] + start + makespan(list(serial * slow), w)
    return {"warm": warm, "inflation": inflation, "model": model, "loaded": loaded}


def makespan(times: list[float], workers: int) -> float:
    """Finish time of ``times`` dealt in order, each to the first free of ``workers``."""
    free = [0.0] * workers
    for t in times:
        i = int(np.argmin(free))
        free[i] += t
    return max(free)


def plot_learning(r: dict, runs: int, path: str, note: str) -> None:
    from matplotlib.ticker import NullFormatter

    from activetouch.experiments.plot_style import legend_outside, pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 3.8))
    m = learning_model(r)
    w = list(m["model"])
    perfect = [r["serial"] / k for k in w]
    ax.plot(w, perfect, "-", color="lightgrey", label=f"perfect scaling, {runs} runs")
    ax.plot(w, list(m["model"].values()), "o:", color="grey", label=f"model, {runs} runs")
    ten = learning_model(r, runs=4 * runs)
    ax.plot(
        w, list(ten["model"].values()), "o--", color="tab:purple", label=f"model, {4 * runs} runs"
    )
    ax.plot([1], [r["serial"]], "s", color="tab:blue", label="one process (measured)")
    # side by side at 2 workers, so that no marker hides another
    ax.plot([1.9], [r["pool"]], "^", color="tab:orange", label="--workers 2 (measured)")
    ax.plot([2.1], [r["dask"]], "D", color="tab:green", label="--scheduler, LocalCluster")
    ax.plot([2], [m["loaded"]], "x", color="black", label="model with the measured contention")
    ax.set_xscale("log", base=2)
    ax.set_xticks(w, [str(k) for k in w])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("workers")
    ax.set_ylabel("wall time of a learn call (s)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"learn: bayes-ucb on curvature, {runs} runs measured", fontsize=10)
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    fig.text(0.01, 0.01, note, fontsize=7, color="grey")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=120, bbox_inches="tight")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("part", choices=("episodes", "learning"))
    parser.add_argument("--episodes", type=int, default=20000, help="episodes per grid point")
    parser.add_argument("--runs", type=int, default=4, help="learning runs per learn call")
    parser.add_argument("--trials", type=int, default=32, help="trials per learning run")
    parser.add_argument("--plot", help="write the curve's plot here (and its figures as .json)")
    parser.add_argument("--render", metavar="JSON", help="redraw the plot from saved figures")
    args = parser.parse_args()
    print(f"machine: {machine_note()}, python {platform.python_version()}")
    if args.render:  # redraw a plot from the figures a run saved beside it
        saved = json.loads(Path(args.render).read_text())
        path = str(Path(args.render).with_suffix(".png"))
        if args.part == "episodes":
            plot_episodes(saved["grid"], saved["steps"], path, saved["note"])
        else:
            plot_learning(saved["result"], saved["runs"], path, saved["note"])
        return
    if args.part == "episodes":
        grid, steps = episode_curves(args.episodes)
        saved = {"grid": grid, "steps": steps, "note": machine_note()}
        if args.plot:
            plot_episodes(grid, steps, args.plot, saved["note"])
    else:
        r = learning_curve(args.runs, args.trials)
        saved = {"result": r, "runs": args.runs, "note": machine_note()}
        if args.plot:
            plot_learning(r, args.runs, args.plot, saved["note"])
    if args.plot:
        Path(args.plot).with_suffix(".json").write_text(json.dumps(saved, indent=1))
    print(f"done; {machine_note()}")


if __name__ == "__main__":
    main()
