"""Reproduce dissertation appendix B: particle filters for cylinders and edge angles.

Run by hand from the repository root (about 3.5 minutes on a busy 2-core
machine once the two networks are trained and cached, about 8 minutes the
first time, when it trains them)::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/appendix_b.py

It trains (or loads) the particle agents of :mod:`activetouch.tasks.agents`
for the curvature and orientation tasks and writes, under ``--out``
(``docs/figures/appendix_b`` by default):

- ``table_b2.csv``, ``table_b3.csv``: one 10-tap episode with the active
  focal policy at the dissertation's focal points (-19.95 mm, 9.5 mm),
  started where the dissertation's episodes appear to start (cylinder 3 at
  -29.2 mm; 130 degrees at 16.2 mm): estimated position, move and class or
  angle per step, beside the truth (tables B.2 and B.3);
- ``particles_b2.png``, ``particles_b4.png``: the particles of that episode
  after each resampling, resampled and respawned ones marked (figures B.2
  and B.4), drawn from ``particles_b2.npz``, ``particles_b4.npz`` (the
  particles and true states, so ``--redraw`` can draw them again);
- ``accuracy_curvature.png``, ``accuracy_orientation.png`` and
  ``accuracy.csv``: accuracy and error per tap over ``--episodes`` episodes
  (10 taps each, the same start states for every filter) for the histogram
  and particle filters, in the replay world of section 4.3.2 (recorded test
  taps) and on the simulated TacTip tapping at the true, continuous state;
- ``settings.csv``: the particle filter with B.2's published settings
  (likelihood variance 1, 500 prior particles) beside this library's defaults;
- ``summary.json``: every figure above, the models and the timings;
- ``tables.md``: the tables in Markdown, for ``docs/results.md``.

The histogram filter is the tasks' default agent (BRL histogram likelihood,
moves rounded to whole cells); the particle filter is ``estimator="particle"``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: see benchmarks/particle.py

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from activetouch.actions import Move
from activetouch.estimators import HistogramFilter, ParticleFilter, StateEstimator
from activetouch.experiments import plot_style as style
from activetouch.policies import ActiveFocal
from activetouch.tasks.agents import ParticleAgent
from activetouch.tasks.datasets import CYLINDER_DIAMETERS
from activetouch.tasks.episode import run_episode
from activetouch.tasks.perception import CurvatureTask, FocalPerceptionTask, OrientationTask
from activetouch.tasks.simulated import SimulatedFocalWorld
from activetouch.tasks.world import World

TAPS = 10
SETUPS = {
    # task, focal point (mm), live world, the dissertation's apparent start (what, where),
    # and the tap after which appendix B.4 scores the estimate
    "curvature": (CurvatureTask, -19.95, SimulatedFocalWorld.curvature, (2.0, -29.2), 3),
    "orientation": (OrientationTask, 9.5, SimulatedFocalWorld.orientation, (130.0, 16.2), 2),
}


class FixedTaps(ActiveFocal):
    """The active focal policy without its decision rule: every episode makes ``TAPS`` taps."""

    def decide(self, state):
        return self.next_move(state)


class OwnGenerator(World):
    """A world whose episode ``e`` draws from its own generator ``(seed, e)``.

    Every filter then meets the same start states and the same sensor
    noise, however many numbers its own reset draws from the episode's
    generator: the comparisons are paired.
    """

    def __init__(self, world: World, seed: int) -> None:
        self.world, self.seed, self.episodes = world, seed, 0

    def reset(self, rng: np.random.Generator):
        self.episodes += 1
        return self.world.reset(np.random.default_rng([self.seed, self.episodes]))

    def act(self, move: Move):
        return self.world.act(move)

    @property
    def true_state(self) -> dict[str, float]:
        return self.world.true_state


class Recorder(StateEstimator):
    """A particle filter that keeps its particles after every resampling (for the figures)."""

    def __init__(self, f: ParticleFilter) -> None:
        self.f = f
        self.snapshots: list[tuple[dict[str, np.ndarray], np.ndarray]] = []

    def _snap(self) -> None:
        states = {k: np.array(v) for k, v in self.f.belief.states.items()}
        self.snapshots.append((states, np.array(self.f.respawned)))

    def reset(self, rng=None) -> None:
        self.f.reset(rng)
        self.snapshots = []
        self._snap()

    def predict(self, action: Move) -> None:
        self.f.predict(action)
        self._snap()

    def update(self, observation) -> None:
        self.f.update(observation)

    @property
    def belief(self):
        return self.f.belief

    def summary(self):
        return self.f.summary()


def policy(task: FocalPerceptionTask, focal: float, grid: bool) -> FixedTaps:
    resolution = task.where_axis.spacing if grid else None
    return FixedTaps(0.5, focal, task.where_name, task.what_name, resolution=resolution)


def what_error(task: FocalPerceptionTask, estimate: float, truth: float) -> float:
    if task.what_period is None:
        return float(estimate != truth)
    return float(abs((estimate - truth + 180.0) % 360.0 - 180.0))


def errors(task, estimator, world, focal, episodes, seed):
    """``(what, where)`` errors per episode and tap, shape ``(episodes, TAPS)`` each."""
    grid = isinstance(estimator, HistogramFilter)
    paired = OwnGenerator(world, seed)
    rng = np.random.default_rng(seed)
    what, where = np.empty((episodes, TAPS)), np.empty((episodes, TAPS))
    for e in range(episodes):
        ep = run_episode(paired, estimator, policy(task, focal, grid), rng, TAPS)
        for t, (s, truth) in enumerate(zip(ep.states, ep.true_states, strict=True)):
            what[e, t] = what_error(task, s.estimate[task.what_name], truth[task.what_name])
            where[e, t] = abs(s.estimate[task.where_name] - truth[task.where_name])
    return what, where


def per_tap(task, what, where) -> dict[str, list[float]]:
    """Per-tap summaries: accuracy or angle error, and position error."""
    out = {
        "position_median_mm": np.median(where, axis=0),
        "position_within_0.1mm": np.mean(where < 0.1, axis=0),
        "position_within_0.01mm": np.mean(where < 0.01, axis=0),
    }
    if task.what_period is None:
        out["class_accuracy"] = 1 - what.mean(axis=0)
        out["class_and_position_0.1mm"] = np.mean((what == 0) & (where < 0.1), axis=0)
    else:
        out["angle_median_deg"] = np.median(what, axis=0)
        out["angle_within_1deg"] = np.mean(what < 1.0, axis=0)
        out["angle_within_2deg"] = np.mean(what < 2.0, axis=0)
        out["angle_1deg_and_position_0.1mm"] = np.mean((what < 1.0) & (where < 0.1), axis=0)
    return {k: [round(float(x), 4) for x in v] for k, v in out.items()}


def table_episode(task, agent, focal, live, start):
    """One 10-tap episode from ``start`` on the simulated TacTip: rows and particle snapshots."""
    recorder = Recorder(agent(task))
    focal_policy = policy(task, focal, False)
    ep = run_episode(live(start=start), recorder, focal_policy, np.random.default_rng(2), TAPS)
    # the episode ends at the tenth tap; its move is the one the policy would make next
    moves = [*ep.actions, focal_policy.next_move(ep.states[-1])]
    rows = []
    for s, truth, move in zip(ep.states, ep.true_states, moves, strict=True):
        row = {
            "step": s.step,
            "estimated_position_mm": round(s.estimate[task.where_name], 2),
            "estimated_move_mm": round(move.delta[task.where_name], 2),
            f"estimated_{task.what_name}": round(s.estimate[task.what_name], 2),
            f"P({task.what_name})": round(s.probability[task.what_name], 4),
            "true_position_mm": round(truth[task.where_name], 2),
            f"true_{task.what_name}": round(truth[task.what_name], 2),
        }
        if task.what_period is None:  # the dissertation numbers the cylinders 1 to 5
            row["estimated_object"] = int(row["estimated_object"]) + 1
            row["true_object"] = int(row["true_object"]) + 1
        else:
            row["estimated_angle_rounded"] = int(10 * round(s.estimate["angle"] / 10) % 360)
        rows.append(row)
    return rows, recorder.snapshots, ep.true_states


def scatter_particles(ax, x, y, fresh, first: bool, size: float = 14) -> None:
    kept = ~fresh
    ax.scatter(
        x[kept],
        y[kept],
        s=size,
        facecolors="none",
        edgecolors="tab:blue",
        lw=0.6,
        label="sampled particle" if first else "resampled and moved particle",
    )
    if fresh.any():
        ax.scatter(
            x[fresh],
            y[fresh],
            s=size * 1.3,
            marker="x",
            color="tab:red",
            lw=0.8,
            label="respawned particle",
        )


def save_particles(task, snapshots, truths, path: Path) -> None:
    """The particles of every snapshot and the true states, for :func:`plot_particles`.

    Particles are stored in single precision (to about 4e-6 mm and 3e-5 degrees), which
    halves the file for a figure that cannot show the difference.
    """
    arrays: dict[str, np.ndarray] = {
        "names": np.array([task.where_name, task.what_name]),
        "classes": np.array(task.what_period is None),
        "true_where": np.array([t[task.where_name] for t in truths]),
        "true_what": np.array([t[task.what_name] for t in truths]),
    }
    for i, (states, fresh) in enumerate(snapshots):
        arrays[f"where_{i}"] = states[task.where_name].astype(np.float32)
        arrays[f"what_{i}"] = states[task.what_name].astype(np.float32)
        arrays[f"respawned_{i}"] = fresh
    np.savez_compressed(path, **arrays)


def _zoom_limits(values: np.ndarray, truth: float, least: float) -> tuple[float, float]:
    """Limits round the truth that take in the central 98% of ``values`` (half-width >= least)."""
    lo, hi = np.quantile(values, [0.01, 0.99]) if values.size else (truth, truth)
    half = max(least, 1.15 * max(truth - lo, hi - truth))
    return truth - half, truth + half


def plot_particles(stored: Path, path: Path, figure: str) -> Figure:
    """Particles before the first tap and after each of the next resamplings, with a zoom.

    ``stored`` is the ``.npz`` of :func:`save_particles`; returns the (saved and closed) figure.
    """
    data = np.load(stored)
    where_name = str(data["names"][0])
    classes = bool(data["classes"])
    snapshots = sum(1 for k in data.files if k.startswith("where_"))
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.8), sharex=True, sharey=True)
    rng = np.random.default_rng(0)  # jitter of the cylinder rows only, so stacked particles show
    for i, ax in enumerate(axes.flat[: min(6, snapshots)]):
        x, fresh = data[f"where_{i}"], data[f"respawned_{i}"].astype(bool)
        y = data[f"what_{i}"] + (1 + rng.uniform(-0.3, 0.3, x.size) if classes else 0)
        scatter_particles(ax, x, y, fresh, i == 0)
        j = min(i, data["true_where"].size - 1)  # the sensor's state at the next tap
        tx, ty = float(data["true_where"][j]), float(data["true_what"][j]) + (1 if classes else 0)
        ax.axvline(tx, color="k", ls=":", lw=0.8, label="true state")
        ax.axhline(ty, color="k", ls=":", lw=0.8)
        if i > 0:  # the resampled cluster is far narrower than the panel: zoom in on it
            zoom = ax.inset_axes([0.09, 0.08, 0.34, 0.34])
            scatter_particles(zoom, x, y, fresh, False, size=8)
            zoom.axvline(tx, color="k", ls=":", lw=0.8)
            zoom.axhline(ty, color="k", ls=":", lw=0.8)
            # the inset shows the true row only (cylinders), so it takes in that row's particles
            near = ~fresh & ((np.abs(y - ty) < 0.5) if classes else True)
            zoom.set_xlim(*_zoom_limits(x[near], tx, 0.05))
            zoom.set_ylim(*((ty - 0.45, ty + 0.45) if classes else _zoom_limits(y[~fresh], ty, 1)))
            zoom.xaxis.set_major_locator(MaxNLocator(3))
            if classes:  # one jittered row: its number is the only tick that means anything
                zoom.set_yticks([ty], [f"{ty:.0f}"])
            else:
                zoom.yaxis.set_major_locator(MaxNLocator(3))
            zoom.tick_params(labelsize=6.5, pad=1.5)
            zoom.set_facecolor("#f4f4f4")
            zoom.set_title("zoom (mm" + (")" if classes else ", deg)"), fontsize=7, pad=2)
        title = "prior" if i == 0 else f"after tap {i}, resampling and the move"
        counts = f"{(~fresh).sum()} particles" + (f", {fresh.sum()} respawned" if i else "")
        ax.set_title(f"({'abcdef'[i]}) {title}\n{counts}", fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(f"{where_name} (mm)")
    for ax in axes[:, 0]:
        if classes:
            ax.set_ylabel("cylinder, diameter (mm)\n(rows jittered)")
            labels = [f"{k + 1}: {d:g}" for k, d in enumerate(CYLINDER_DIAMETERS)]
            ax.set_yticks(range(1, 6), labels)
        else:
            ax.set_ylabel("edge angle (deg)")
            ax.set_yticks(range(0, 361, 60))
    fig.suptitle(
        f"Particle distributions per step, as in figure {figure} (simulated TacTip; "
        "each inset zooms on the resampled particles round the true state)"
    )
    fig.tight_layout()
    style.legend_below(fig)
    style.save(fig, path)
    return fig


def plot_accuracy(name: str, per_tap: dict[str, dict[str, list[float]]], path: Path) -> None:
    """Accuracy and errors per tap of each ``"filter, world"`` in ``per_tap`` (summary.json)."""
    first = next(iter(per_tap.values()))
    taps = np.arange(1, len(next(iter(first.values()))) + 1)
    if "angle_within_2deg" not in first:
        panels = [
            ("class_accuracy", "cylinder right (fraction of episodes)", False),
            ("position_within_0.1mm", "position within 0.1 mm\n(fraction of episodes)", False),
            ("position_median_mm", "median position error (mm)", True),
        ]
    else:
        panels = [
            ("angle_within_2deg", "angle within 2 deg\n(fraction of episodes)", False),
            ("angle_median_deg", "median angle error (deg)", True),
            ("position_median_mm", "median position error (mm)", True),
        ]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    styles = {"histogram": ("tab:orange", "s"), "particle": ("tab:blue", "o")}
    for ax, (key, label, log) in zip(axes, panels, strict=True):
        for series, r in per_tap.items():
            filt, world = series.split(", ")
            colour, marker = styles[filt]
            ax.plot(
                taps,
                r[key],
                color=colour,
                marker=marker,
                ms=4,
                ls="-" if world == "live" else "--",
                label=f"{filt} filter, "
                + ("simulated TacTip" if world == "live" else "replayed test taps"),
            )
        ax.set_xlabel("taps")
        ax.set_ylabel(label)
        ax.set_xticks(taps)
        ax.grid(alpha=0.3)
        if log:  # linear below 0.01: a filter on the replay grid can be exactly right
            ax.set_yscale("symlog", linthresh=0.01)
            ax.set_ylim(bottom=0)
        else:
            ax.set_ylim(0, 1.02)
    fig.suptitle(
        f"{name}: histogram vs particle filter, active focal policy "
        "(error axes logarithmic, linear below 0.01)"
    )
    fig.tight_layout()
    style.legend_below(fig, axes[0])
    style.save(fig, path)


def redraw(out: Path) -> None:
    """Redraw the figures from ``summary.json`` and the particles' ``.npz`` files."""
    summary = json.loads((out / "summary.json").read_text())
    for name in SETUPS:
        plot_accuracy(name, summary[name]["per_tap"], out / f"accuracy_{name}.png")
        print(f"redrew {out / f'accuracy_{name}.png'}")
    for figure in ("B.2", "B.4"):
        particles = out / f"particles_{figure.replace('.', '').lower()}"
        if particles.with_suffix(".npz").is_file():
            plot_particles(particles.with_suffix(".npz"), particles.with_suffix(".png"), figure)
            print(f"redrew {particles.with_suffix('.png')}")
        else:
            print(f"{particles.with_suffix('.npz')} is missing: rerun to redraw figure {figure}")


def markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def write_csv(path: Path, rows: list[dict], first: tuple[str, ...]) -> None:
    keys = list(first) + sorted({k for r in rows for k in r} - set(first))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def compare_filters(task, agent, focal, live, episodes, seed):
    """Per-tap summaries and ms per episode of both filters in both worlds."""
    results, timings = {}, {}
    for world_name, world in (("replay", task.world), ("live", live())):
        for filt in ("histogram", "particle"):
            estimator = task.estimator() if filt == "histogram" else agent(task)
            t = time.perf_counter()
            what, where = errors(task, estimator, world, focal, episodes, seed)
            timings[f"{filt}, {world_name}"] = round((time.perf_counter() - t) / episodes * 1e3, 1)
            results[(world_name, filt)] = per_tap(task, what, where)
    return results, timings


def compare_settings(task, agent, focal, live, scored_tap, episodes, seed):
    """The particle filter with B.2's published settings and with this library's defaults."""
    variants = (
        (
            "B.2 as published: variance 1, 500 prior particles",
            ParticleAgent(1.0, initial_particles=500),
        ),
        ("variance 1, 20000 prior particles", ParticleAgent(variance=1.0)),
        ("held-out variance, 500 prior particles", ParticleAgent(initial_particles=500)),
        ("held-out variance, 20000 prior particles (default)", agent),
    )
    rows = []
    for label, variant in variants:
        r = per_tap(task, *errors(task, variant(task), live(), focal, episodes, seed))
        rows.append(
            {"settings": label, "tap": scored_tap} | {k: v[scored_tap - 1] for k, v in r.items()}
        )
    return rows


def run_task(
    name: str, out: Path, episodes: int, seed: int
) -> tuple[dict, list[str], list[dict], list[dict]]:
    """Everything for one task: the table, the particle figure, the accuracy runs."""
    make, focal, live, start, scored_tap = SETUPS[name]
    t0 = time.perf_counter()
    task = make()
    agent = ParticleAgent()
    model = agent.likelihood(task)
    info = {
        "network": f"{model.n_inputs}-{model.hidden_size}-{model.n_outputs}",
        "training_iterations": model.iterations,
        "validation_mse": model.validation_losses[model.hidden_size],
        "variance": model.variance,
        "task_and_model_s": round(time.perf_counter() - t0, 1),
    }
    table, figure = ("B2", "B.2") if name == "curvature" else ("B3", "B.4")
    rows, snapshots, truths = table_episode(task, agent, focal, live, start)
    write_csv(out / f"table_{table.lower()}.csv", rows, ("step",))
    particles = out / f"particles_{figure.replace('.', '').lower()}"
    save_particles(task, snapshots, truths, particles.with_suffix(".npz"))
    plot_particles(particles.with_suffix(".npz"), particles.with_suffix(".png"), figure)
    results, timings = compare_filters(task, agent, focal, live, episodes, seed)
    plot_accuracy(
        name, {f"{f}, {w}": r for (w, f), r in results.items()}, out / f"accuracy_{name}.png"
    )
    settings = compare_settings(task, agent, focal, live, scored_tap, episodes, seed)
    md = [
        f"### Table {table[0]}.{table[1]} ({name}, simulated TacTip)",
        "",
        markdown(rows),
        "",
        f"### Settings ({name}, simulated TacTip, after tap {scored_tap})",
        "",
        markdown(settings),
        "",
    ]
    accuracy = [
        {"task": name, "world": w, "filter": f, "tap": t + 1} | {k: v[t] for k, v in r.items()}
        for (w, f), r in results.items()
        for t in range(TAPS)
    ]
    part = {
        "model": info,
        "ms_per_episode": timings,
        "per_tap": {f"{f}, {w}": r for (w, f), r in results.items()},
        "settings": settings,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(f"{name}: done in {part['seconds']} s", flush=True)
    return part, md, [{"task": name} | s for s in settings], accuracy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/appendix_b"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--redraw",
        action="store_true",
        help="redraw the figures from --out's summary.json and particle files, and stop",
    )
    args = parser.parse_args()
    if args.redraw:
        redraw(args.out)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    summary: dict = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}",
        "episodes": args.episodes,
        "cylinder_diameters_mm": list(CYLINDER_DIAMETERS),
    }
    md, settings, accuracy = [], [], []
    for name in SETUPS:
        summary[name], m, s, a = run_task(name, args.out, args.episodes, args.seed)
        md, settings, accuracy = md + m, settings + s, accuracy + a
    write_csv(args.out / "accuracy.csv", accuracy, ("task", "world", "filter", "tap"))
    write_csv(args.out / "settings.csv", settings, ("task", "settings", "tap"))
    summary["total_s"] = round(time.perf_counter() - start, 1)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    (args.out / "tables.md").write_text("\n".join(md))
    print(f"total {summary['total_s']} s; wrote {args.out}")


if __name__ == "__main__":
    main()
