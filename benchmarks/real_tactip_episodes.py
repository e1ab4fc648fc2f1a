"""The edge task on the real TacTip taps: single-tap and per-tap accuracy, BO policy, surface.

Reads ``../shared/data/real-tactip/edge_2d/tap_train`` (or ``$ACTIVETOUCH_SHARED``),
splits it at random (``--seed``; 80% train, 20% replayed), builds
:class:`activetouch.tasks.edge.EdgeTask` with the histogram filter and the
particle filter, and prints: single-tap scores of each estimator's
posterior mean; per-tap scores after 1-10 taps of episodes that tap at a
fixed focal point; the return of the active focal policy learned by
Bayesian optimisation against the best point of a brute-force surface.
``--figures DIR`` also draws the figures of docs/results.md.

Usage: ``python benchmarks/real_tactip_episodes.py [--seed 0] [--figures DIR] [--json FILE]``;
``--redraw-surface docs/figures/real_tactip/surface.json`` redraws the surface from its numbers.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import cv2
import matplotlib
import numpy as np

from activetouch.datasets import read_bristol
from activetouch.datasets.bristol import read_targets
from activetouch.datasets.pose_error import angle_class, angle_difference, pose_scores, random_split
from activetouch.search import Bounds, make_optimiser, optimise
from activetouch.tasks.edge import EdgeTask

SHARED = Path(
    os.environ.get("ACTIVETOUCH_SHARED", Path(__file__).resolve().parents[1] / ".." / "shared")
)
FOLDER = SHARED / "data" / "real-tactip" / "edge_2d" / "tap_train"


def tap_curve(out: dict[str, np.ndarray]) -> list[dict[str, float]]:
    """Scores after each tap from :meth:`EdgeTask.per_tap`'s errors.

    ``replay_ceiling`` is the class exact of the circular mean of the
    answering recordings' own angles so far: what a perfect estimator of
    the recordings would score against the requested angle.
    """
    rows = []
    truth = out["true_angle"][:, 0]
    for t in range(out["angle_error"].shape[1]):
        k = out["class_offset"][:, t]
        phi = np.radians(truth[:, None] + out["replay_offset"][:, : t + 1])
        seen = np.degrees(np.arctan2(np.sin(phi).mean(1), np.cos(phi).mean(1)))
        rows.append(
            {
                "taps": t + 1,
                "position_mae": float(np.abs(out["position_error"][:, t]).mean()),
                "angle_mae": float(np.abs(out["angle_error"][:, t]).mean()),
                "class_exact": float(np.mean(k == 0)),
                "class_within_one": float(np.mean(np.abs(k) <= 1)),
                "replay_ceiling": float(np.mean(angle_class(seen) == angle_class(truth))),
            }
        )
    return rows


def calibration(task: EdgeTask) -> dict[str, list[float]]:
    """Held-out squared residuals over the variance each tap is given (1: calibrated).

    Per modelled value for the per-tap noise and the isotropic one, and for
    the shallowest and the deepest third of the taps by predicted depth.
    """
    test = task.data.test
    z = task.features(test)
    states = {"position": test.label("position"), "angle": test.label("angle")}
    r2 = (task.modelled_features(test) - task.model.mean_observation(states)) ** 2
    per_tap = r2 / task.tap_model.noise(z)
    isotropic = r2 / np.asarray(task.model.noise_variance)
    depth = z[:, -1]
    thirds = (depth < np.quantile(depth, 1 / 3), depth > np.quantile(depth, 2 / 3))
    return {
        "per_tap": per_tap.mean(0).tolist(),
        "isotropic": isotropic.mean(0).tolist(),
        "per_tap_shallow_deep": [float(per_tap[m].mean()) for m in thirds],
        "isotropic_shallow_deep": [float(isotropic[m].mean()) for m in thirds],
    }


def by_bins(values: np.ndarray, error: np.ndarray, edges: list[float]) -> list[dict]:
    """Mean absolute ``error`` of the taps whose ``values`` fall between consecutive ``edges``."""
    return [
        {"from": lo, "to": hi, "mae": float(np.abs(error[(values >= lo) & (values < hi)]).mean())}
        for lo, hi in itertools.pairwise(edges)
    ]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="split seed")
    parser.add_argument("--episodes", type=int, default=1000, help="histogram episodes per curve")
    parser.add_argument("--particle-episodes", type=int, default=200, help="particle episodes")
    parser.add_argument("--trials", type=int, default=30, help="BO trials")
    parser.add_argument("--figures", type=Path, default=None, help="write figures here")
    parser.add_argument("--json", type=Path, default=None, help="write the numbers here")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    rec = read_bristol(FOLDER)
    tr, te = random_split(len(rec), 0.2, args.seed)
    train, test = rec.subset(tr), rec.subset(te)
    truth = (test.label("pose_2"), test.label("pose_6"))
    results: dict = {"seed": args.seed, "train": len(train), "test": len(test)}
    pins = train.dataset.displacements()[:, 1].reshape(len(train), -1)
    from scipy.spatial import cKDTree

    _, nn = cKDTree(pins).query(test.dataset.displacements()[:, 1].reshape(len(test), -1), k=5)
    rad = np.radians(train.label("pose_6")[nn])
    knn_angle = np.degrees(np.arctan2(np.sin(rad).sum(1), np.cos(rad).sum(1)))
    results["knn_pins_angle_mae"] = pose_scores(
        train.label("pose_2")[nn].mean(1), knn_angle, *truth
    )["angle_mae"]
    tasks = {
        "histogram": EdgeTask(train, test),
        "particle": EdgeTask(train, test, estimator="particle"),
        # the replay of the first version: the 2 nearest in 1 mm = 5 degrees, repeats allowed
        "histogram_old_replay": EdgeTask(
            train, test, replay_k=2, what_scale=5.0, replay_fresh=False
        ),
        # the observation model of the first version: every tap has the held-out noise
        "histogram_isotropic": EdgeTask(train, test, noise={}),
    }
    print(f"split seed {args.seed}: tasks built in {time.perf_counter() - t0:.0f} s", flush=True)
    focal = [0.99, 0.0]  # per-tap curves: tap at the edge's centre line, never stop early
    for name, task in tasks.items():
        count = args.particle_episodes if name == "particle" else None
        s = task.single_tap(count)
        results[f"single_{name}"] = pose_scores(
            s["position"], s["angle"], truth[0][:count], truth[1][:count]
        )
        if name == "histogram":
            error = angle_difference(s["angle"], truth[1])
            results["single_by_depth"] = by_bins(
                test.label("pose_3"), error, [3, 3.5, 4, 4.5, 5.01]
            )
            results["single_by_position"] = by_bins(truth[0], error, [-6, -4, -2, 0, 2, 4, 6.01])
        n = args.particle_episodes if name == "particle" else args.episodes
        taps = None if name in ("histogram", "particle") else 3  # the ablations: 3 taps
        out = task.per_tap(focal, n, np.random.default_rng(args.seed + 100), taps=taps)
        curve = tap_curve(out)
        results[f"curve_{name}"] = curve
        print(name, "single tap", results[f"single_{name}"], flush=True)
        for row in curve:
            print(f"  {name} after {row['taps']} taps: {row}", flush=True)
    results["calibration"] = calibration(tasks["histogram"])
    for key in ("single_by_depth", "single_by_position", "calibration"):
        print(key, results[key])
    task = tasks["histogram"]
    bounds = Bounds(*task.param_bounds)
    res = optimise(task, make_optimiser("bayes-ei", bounds, rng=args.seed, n_init=10),
                   trials=args.trials, samples=10, seed=args.seed)  # fmt: skip
    theta = res.recommendation
    rng = np.random.default_rng(args.seed + 7)
    learned = task.returns(np.repeat(theta[None], 400, axis=0), rng)
    thresholds = np.array([0.5, 0.7, 0.8, 0.9, 0.95, 0.99])
    focals = np.linspace(-5.0, 5.0, 6)
    surface = task.surface(thresholds, focals, 40, np.random.default_rng(args.seed + 8))
    best = surface.argmax()
    best_returns = task.returns(np.repeat([best[:2]], 400, axis=0), rng)
    results["policy"] = {
        "learned_theta": theta.tolist(),
        "learned_return": float(learned.mean()),
        "learned_return_se": float(learned.std() / np.sqrt(learned.size)),
        "surface_best_theta": list(best[:2]),
        "surface_best_return_fresh": float(best_returns.mean()),
        "surface_best_return_se": float(best_returns.std() / np.sqrt(best_returns.size)),
        "surface_mean": surface.mean.tolist(),
        "thresholds": thresholds.tolist(),
        "focal_points": focals.tolist(),
        "c": task.c,
    }
    print("policy", {k: v for k, v in results["policy"].items() if k != "surface_mean"})
    print(f"total {time.perf_counter() - t0:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    if args.figures:
        draw_figures(rec, tasks["histogram"], results, args.figures)


def draw_figures(rec, task: EdgeTask, results: dict, folder: Path) -> None:
    """Real frames, matched pins, a belief during an episode, per-tap curves, the surface."""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    names = read_targets(rec.folder)[0]
    angles, depth = rec.label("pose_6"), rec.label("pose_3")
    picks = [int(np.argmin(np.abs(angles - a) + 10 * (depth < 4.5))) for a in (-120, 0, 90)]
    fig, ax = plt.subplots(2, 3, figsize=(9, 6.2))
    for j, i in enumerate(picks):
        raw = cv2.imread(str(rec.folder / "images" / names[i]), cv2.IMREAD_GRAYSCALE)
        ax[0, j].imshow(raw, cmap="gray")
        ax[0, j].set_title(
            f"{names[i]}: angle {angles[i]:.0f} deg\nposition {rec.label('pose_2')[i]:.1f} mm, "
            f"depth {depth[i]:.1f} mm",
            fontsize=8,
        )
        ax[1, j].imshow(rec.images[i], cmap="gray")
        ax[1, j].set_title("rim masked", fontsize=8)
    for a in ax.ravel():
        a.set_xlabel("x (px)", fontsize=7)
        a.set_ylabel("y (px)", fontsize=7)
        a.tick_params(labelsize=6)
    fig.suptitle("Real TacTip frames (128 x 128, binarised by the rig) and the pins' disk")
    fig.tight_layout()
    fig.savefig(folder / "frames.png", dpi=110)
    plt.close(fig)

    i = picks[1]
    ref, pins = rec.dataset.taps[i, 0], rec.dataset.taps[i, 1]
    found = rec.found[i]
    fig, ax = plt.subplots(figsize=(6.4, 6))
    ax.imshow(rec.images[i], cmap="gray", alpha=0.5)
    ax.plot(*ref.T, "o", ms=2.5, color="tab:blue", label=f"reference layout ({len(ref)} pins)")
    d = (pins - ref) * 5
    ax.quiver(*ref.T, d[:, 0], -d[:, 1], color="tab:red", angles="xy", scale_units="xy",
              scale=1, width=0.003, label="displacement x 5")  # fmt: skip
    ax.plot(*pins[~found].T, "x", color="tab:orange", ms=6, label="no blob of its own")
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")
    ax.set_title(f"Matched pins of {names[i]} (angle {angles[i]:.0f} deg)")
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "matched_pins.png", dpi=110)
    plt.close(fig)

    rng = np.random.default_rng(3)
    f = task.estimator()
    f.reset(rng)
    z = task.world.set_state({"position": -3.0, "angle": 47.0}, rng)
    policy = task.policy([0.99, 0.0])
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.8), sharey=True)
    for t in range(3):
        f.update(z)
        p = f.belief.prob
        lo, hi = task.where_range
        im = ax[t].imshow(p.T, origin="lower", aspect="auto", cmap="viridis",
                          extent=[lo, hi, 0, 360])  # fmt: skip
        truth = task.world.true_state
        ax[t].plot(truth["position"], truth["angle"] % 360, "r+", ms=12, label="true state")
        ax[t].set_title(f"after tap {t + 1} at {truth['position']:.1f} mm", fontsize=9)
        ax[t].set_ylim(truth["angle"] % 360 - 45, truth["angle"] % 360 + 45)  # where the mass is
        ax[t].set_xlabel("position across the edge (mm)")
        fig.colorbar(im, ax=ax[t], label="probability")
        if t < 2:
            move = policy.next_move(f.summary())
            z = task.world.act(move)
            f.predict(move)
    ax[0].set_ylabel("edge angle (deg)")
    ax[0].legend(loc="upper right", fontsize=7)
    fig.suptitle("Histogram-filter belief over (position, angle class), real replayed taps")
    fig.tight_layout()
    fig.savefig(folder / "belief.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    for name, style in (("histogram", "o-"), ("particle", "s--")):
        c = results[f"curve_{name}"]
        taps = [r["taps"] for r in c]
        ax[0].plot(taps, [r["angle_mae"] for r in c], style, label=f"{name} filter")
        ax[1].plot(taps, [100 * r["class_exact"] for r in c], style, label=f"{name}: exact")
        ax[1].plot(taps, [100 * r["class_within_one"] for r in c], style, alpha=0.5,
                   label=f"{name}: within one")  # fmt: skip
    c = results["curve_histogram"]
    ax[1].plot(taps, [100 * r["replay_ceiling"] for r in c], ":", color="black",
               label="replay ceiling (answering\nrecordings' own angles)")  # fmt: skip
    ax[1].axhline(85, color="tab:red", lw=0.8, ls="--", label="issue 15: 85% exact at 3 taps")
    ax[0].axhline(results["knn_pins_angle_mae"], color="gray", ls=":", label="5-NN on pins, 1 tap")
    ax[0].set_xlabel("taps")
    ax[0].set_ylabel("angle MAE (deg)")
    ax[1].set_xlabel("taps")
    ax[1].set_ylabel("10-degree class right (%)")
    ax[0].legend(fontsize=7)
    ax[1].set_ylim(50, 101)  # room for the legend below the curves
    ax[1].legend(fontsize=6.5, loc="lower right", ncol=2)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "per_tap.png", dpi=110)
    plt.close(fig)

    draw_surface(results["policy"], folder / "surface.png")
    (folder / "surface.json").write_text(json.dumps(results["policy"], indent=1))


def draw_surface(pol: dict, path: Path) -> Path:
    """The brute-force surface with the best cell and BO's policy marked (redrawable from JSON)."""
    from activetouch.experiments.plot_style import legend_below, pyplot, save, top_of_range

    plt = pyplot()
    mean = np.array(pol["surface_mean"])
    scale = top_of_range(mean)
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    im = ax.imshow(mean, origin="lower", aspect="auto", cmap="viridis", vmin=scale.vmin,
                   vmax=scale.vmax, extent=[pol["focal_points"][0] - 1,
                                            pol["focal_points"][-1] + 1, -0.5,
                                            len(pol["thresholds"]) - 0.5])  # fmt: skip
    ax.set_yticks(range(len(pol["thresholds"])), [f"{t:g}" for t in pol["thresholds"]])
    ax.set_xlabel("focal point (mm across the edge)")
    ax.set_ylabel("decision threshold (probability)")
    fig.colorbar(im, extend=scale.extend,
                 label=scale.label(f"mean return -(c T + e), c = {pol['c']:g}"))  # fmt: skip
    rows = np.arange(len(pol["thresholds"]))
    bt, bf = pol["surface_best_theta"]
    ax.plot(bf, np.interp(bt, pol["thresholds"], rows), "s", ms=13, mfc="none", mec="tab:orange",
            mew=2.5, label="best cell (brute force, 40 episodes a cell)")  # fmt: skip
    th, fp = pol["learned_theta"]
    ax.plot(fp, np.interp(th, pol["thresholds"], rows), "r*", ms=12,
            label=f"learned by BO (threshold {th:.3g})")  # fmt: skip
    legend_below(fig, ax, ncol=2)
    ax.set_title("Brute-force surface of the active focal policy (real replay)")
    return save(fig, path)


def redraw_surface(saved: Path) -> Path:
    """Redraw ``surface.png`` beside a ``surface.json`` written by ``--figures``."""
    return draw_surface(json.loads(saved.read_text()), saved.with_suffix(".png"))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--redraw-surface"]:
        print(f"wrote {redraw_surface(Path(sys.argv[2]))}")
    else:
        main()
