"""The figures of chapter 4, headless: each writes a PNG and the data behind it (JSON)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.experiments.brute_force import BruteForce, grid_returns
from activetouch.experiments.learning import LearnSummary


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | os.PathLike, data: dict[str, Any]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    path.with_suffix(".json").write_text(json.dumps(data))
    _pyplot().close(fig)
    return path


def convergence(result, param_names: list[str], path: str | os.PathLike, title: str = "") -> Path:
    """Returns and parameters against trial, like figure 4.5.

    The top panel shows every episode's return (grey) and each trial's mean;
    the others show the candidates (grey) and the recommendation after each
    trial (line) for every parameter.
    """
    plt = _pyplot()
    d = len(param_names)
    fig, axes = plt.subplots(d + 1, 1, figsize=(7, 2.2 * (d + 1)), sharex=True)
    trial = result.trial
    axes[0].plot(trial, result.mean_returns, ".", color="0.6", ms=3, label="candidates")
    means = np.array([result.mean_returns[trial == t].mean() for t in range(result.trials)])
    axes[0].plot(np.arange(result.trials), means, "-", color="C0", lw=1, label="trial mean")
    axes[0].set_ylabel("return")
    axes[0].legend(loc="lower right", fontsize=8)
    for i, name in enumerate(param_names):
        ax = axes[i + 1]
        ax.plot(trial, result.thetas[:, i], ".", color="0.6", ms=3)
        ax.plot(
            np.arange(result.trials),
            result.recommendations[:, i],
            "-",
            color="C3",
            lw=1.5,
            label="recommendation",
        )
        ax.set_ylabel(name)
    axes[1].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("trial")
    if title:
        axes[0].set_title(title)
    data = {
        "trial": trial.tolist(),
        "thetas": result.thetas.tolist(),
        "returns": result.returns.tolist(),
        "recommendations": result.recommendations.tolist(),
        "param_names": param_names,
    }
    return _save(fig, path, data)


def run_boxes(
    summaries: dict[str, LearnSummary],
    path: str | os.PathLike,
    optimum: BruteForce | None = None,
    title: str = "",
) -> Path:
    """Box plots of recommended parameters and their returns across runs (figures 4.6-4.9).

    ``summaries`` maps a label (e.g. the optimiser) to its runs; the solid
    lines are the brute-force optimum.
    """
    plt = _pyplot()
    labels = list(summaries)
    first = summaries[labels[0]]
    names = [*first.param_names, "return"]
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.6))
    data: dict[str, Any] = {"labels": labels, "names": names, "values": {}}
    for j, name in enumerate(names):
        ax = axes[j]
        cols = [
            (s.returns() if name == "return" else s.recommendations()[:, j])
            for s in summaries.values()
        ]
        ax.boxplot(cols)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(name)
        if optimum is not None:
            ref = optimum.value if name == "return" else optimum.theta[j]
            ax.axhline(ref, color="green", lw=1.5)
            if name == "return":
                ax.axhline(optimum.value * 1.05, color="green", lw=1, ls="--")
        data["values"][name] = [np.asarray(c).tolist() for c in cols]
    if title:
        fig.suptitle(title)
    if optimum is not None:
        data["optimum"] = {"theta": optimum.theta.tolist(), "value": optimum.value}
    fig.tight_layout()
    return _save(fig, path, data)


def surface(
    grid: tuple[np.ndarray, np.ndarray],
    values: np.ndarray,
    path: str | os.PathLike,
    names: tuple[str, str] = ("threshold", "focal point (mm)"),
    title: str = "",
    mark: np.ndarray | None = None,
    points: np.ndarray | None = None,
) -> Path:
    """A surface over two policy parameters (figures 4.2, 4.10, 4.13, 4.16, 4.22).

    ``mark`` is a point to highlight (the optimum); ``points`` are sampled
    parameters to overlay (e.g. a Bayesian optimiser's trials).
    """
    plt = _pyplot()
    a, b = grid
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.pcolormesh(b, a, values, shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label="return")
    if points is not None and len(points):
        ax.plot(points[:, 1], points[:, 0], ".", color="white", ms=3, alpha=0.7)
    if mark is not None:
        ax.plot(mark[1], mark[0], "r*", ms=14)
    ax.set_xlabel(names[1])
    ax.set_ylabel(names[0])
    if title:
        ax.set_title(title)
    data = {
        "grid": [a.tolist(), b.tolist()],
        "values": np.asarray(values).tolist(),
        "names": list(names),
        "mark": None if mark is None else np.asarray(mark).tolist(),
        "points": None if points is None else np.asarray(points).tolist(),
    }
    return _save(fig, path, data)


def response_surface(
    optimiser, grid: tuple[np.ndarray, np.ndarray], path: str | os.PathLike, **options: Any
) -> Path:
    """The final GP posterior mean of a Bayesian optimiser over a grid (figure 4.10)."""
    a, b = (np.asarray(g, dtype=float) for g in grid)
    cells = np.stack(np.meshgrid(a, b, indexing="ij"), axis=-1).reshape(-1, 2)
    mean, _ = optimiser.posterior(cells)
    points = np.asarray(optimiser.X, dtype=float).reshape(-1, 2)
    return surface(
        (a, b),
        np.asarray(mean).reshape(a.size, b.size),
        path,
        mark=optimiser.recommend(),
        points=points if points.size else None,
        **options,
    )


def noise_levels(
    task,
    threshold: float,
    focal_points: np.ndarray,
    path: str | os.PathLike,
    rng: np.random.Generator,
    samples: tuple[int, ...] = (1, 10, 100),
) -> Path:
    """Returns along the focal-point axis averaged over 1, 10 and 100 episodes (figure 4.4)."""
    plt = _pyplot()
    thetas = np.c_[np.full(len(focal_points), threshold), focal_points]
    fig, axes = plt.subplots(1, len(samples), figsize=(4 * len(samples), 3.2), sharey=True)
    data: dict[str, Any] = {"threshold": threshold, "focal_points": focal_points.tolist()}
    for ax, k in zip(axes, samples, strict=True):
        r = grid_returns(task, thetas, k, rng).mean(axis=1)
        ax.plot(focal_points, r, ".-", ms=3, lw=0.8)
        ax.set_title(f"mean of {k} episode{'s' if k > 1 else ''}")
        ax.set_xlabel("focal point (mm)")
        data[str(k)] = r.tolist()
    axes[0].set_ylabel(f"return (threshold {threshold:.3g})")
    fig.tight_layout()
    return _save(fig, path, data)


def contour_trajectory(
    episode, radius: float, path: str | os.PathLike, title: str = "", centre=(0.0, 0.0)
) -> Path:
    """The sensor's path round the disk against its edge (figures 4.20, 4.21, 4.23)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(
        centre[0] + radius * np.cos(t),
        centre[1] + radius * np.sin(t),
        "b-",
        lw=1,
        label="disk edge",
    )
    p = episode.path
    ax.plot(p[:, 0], p[:, 1], "k-", lw=0.8)
    for kind, style in (("start", "go"), ("predict", "r."), ("correct", "k.")):
        sel = episode.kind == kind
        ax.plot(p[sel, 0], p[sel, 1], style, ms=4, label=kind)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=8, loc="upper right")
    if title:
        ax.set_title(title)
    data = {
        "path": p.tolist(),
        "kind": episode.kind.tolist(),
        "radius": radius,
        "taps": episode.taps,
        "active_length": episode.active_length,
        "tracking_error": episode.tracking_error,
    }
    return _save(fig, path, data)
