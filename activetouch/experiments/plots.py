"""The figures of chapter 4, headless: each writes a PNG and the data behind it (JSON).

Every figure is drawn from its JSON data alone (:func:`draw`), so a stored
figure can be redrawn in a new style without rerunning its experiment
(:func:`redraw`). The style (units, integer counts, legends, colour scales)
is :mod:`activetouch.experiments.plot_style`'s.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.experiments import plot_style as style
from activetouch.experiments.brute_force import BruteForce, grid_returns
from activetouch.experiments.learning import LearnSummary

Data = dict[str, Any]


def _write(path: str | os.PathLike, data: Data) -> Path:
    """Draw ``data`` into the PNG at ``path`` and store the data beside it (``.json``)."""
    path = Path(path)
    style.save(draw(data), path)
    path.with_suffix(".json").write_text(json.dumps(data))
    return path


def convergence(result, param_names: list[str], path: str | os.PathLike, title: str = "") -> Path:
    """Returns and parameters against trial, like figure 4.5.

    The top panel shows every candidate's return (grey) and each trial's mean
    (over more than 200 trials, the mean of the last 2%: single trials are
    noise); the others show the candidates (grey) and the recommendation
    after each trial (line) for every parameter. Trials are numbered from 0.
    """
    data = {
        "figure": "convergence",
        "title": title,
        "trial": np.asarray(result.trial).tolist(),
        "thetas": np.asarray(result.thetas).tolist(),
        "returns": np.asarray(result.returns).tolist(),
        "recommendations": np.asarray(result.recommendations).tolist(),
        "param_names": list(param_names),
    }
    return _write(path, data)


def _draw_convergence(data: Data):
    plt = style.pyplot()
    names = data["param_names"]
    trial = np.asarray(data["trial"], dtype=int)
    thetas = np.asarray(data["thetas"], dtype=float).reshape(trial.size, -1)
    returns = np.asarray(data["returns"], dtype=float).reshape(trial.size, -1).mean(axis=1)
    recs = np.asarray(data["recommendations"], dtype=float).reshape(-1, len(names))
    trials = np.arange(len(recs))
    fig, axes = plt.subplots(
        len(names) + 1, 1, figsize=(7, 2.2 * (len(names) + 1)), sharex=True, squeeze=False
    )
    axes = axes[:, 0]
    axes[0].plot(trial, returns, ".", color="0.5", ms=3, label="candidate", zorder=3)
    means = np.array([returns[trial == t].mean() if np.any(trial == t) else np.nan for t in trials])
    # Over thousands of trials the trials' means are noise: a running mean shows the trend.
    window = len(trials) // 50 if len(trials) > 200 else 1
    if window > 1:
        means = np.convolve(means, np.ones(window) / window, mode="valid")
    axes[0].plot(
        trials[window - 1 :],
        means,
        "-",
        color="C0",
        lw=1.2,
        label="mean of the trial" if window == 1 else f"mean of the last {window} trials",
    )
    axes[0].set_ylabel(style.axis_label("return"))
    style.legend_outside(axes[0])
    for i, name in enumerate(names):
        ax = axes[i + 1]
        ax.plot(trial, thetas[:, i], ".", color="0.5", ms=3, label="candidate", zorder=3)
        ax.plot(trials, recs[:, i], "-", color="C3", lw=1.5, label="recommendation")
        ax.set_ylabel(style.axis_label(name))
        style.legend_outside(ax)
    axes[-1].set_xlabel(style.axis_label("trial"))
    style.integer_ticks(axes[-1].xaxis)
    if data.get("title"):
        axes[0].set_title(data["title"])
    fig.tight_layout()
    return fig


def run_boxes(
    summaries: dict[str, LearnSummary],
    path: str | os.PathLike,
    optimum: BruteForce | None = None,
    title: str = "",
) -> Path:
    """Recommended parameters and their returns across runs, one box per label (figures 4.6-4.9).

    ``summaries`` maps a label (e.g. the optimiser) to its runs. Every run is
    a point over its label's box (quartiles, whiskers to the range); the
    solid lines are the brute-force optimum, the dashed one the return
    within 5% of it.
    """
    labels = list(summaries)
    first = summaries[labels[0]]
    names = [*first.param_names, "return"]
    values = {
        name: [
            np.asarray(s.returns() if name == "return" else s.recommendations()[:, j]).tolist()
            for s in summaries.values()
        ]
        for j, name in enumerate(names)
    }
    data: Data = {
        "figure": "run_boxes",
        "title": title,
        "labels": labels,
        "names": names,
        "values": values,
    }
    if optimum is not None:
        data["optimum"] = {"theta": optimum.theta.tolist(), "value": optimum.value}
    return _write(path, data)


def _draw_run_boxes(data: Data):
    plt = style.pyplot()
    labels, names = data["labels"], data["names"]
    optimum = data.get("optimum")
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.8), squeeze=False)
    rng = np.random.default_rng(0)  # the points' sideways jitter only
    for j, name in enumerate(names):
        ax = axes[0, j]
        cols = [np.asarray(c, dtype=float) for c in data["values"][name]]
        if any(c.size > 1 for c in cols):
            boxes = ax.boxplot(
                cols, widths=0.5, whis=(0, 100), showfliers=False, medianprops={"color": "C0"}
            )
            boxes["medians"][0].set_label("median (box: quartiles, whiskers: range)")
        for k, c in enumerate(cols):
            x = k + 1 + rng.uniform(-0.12, 0.12, c.size)
            ax.plot(x, c, "o", ms=4, mfc="none", mec="k", mew=0.8, label="run")
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right", fontsize=8)
        ax.set_xlim(0.4, len(labels) + 0.6)
        ax.set_ylabel(style.axis_label(name))
        shown = list(np.concatenate(cols))
        if optimum is not None:
            ref = optimum["value"] if name == "return" else optimum["theta"][j]
            ax.axhline(ref, color="green", lw=1.5, label="brute-force optimum")
            shown.append(ref)
            if name == "return":
                ax.axhline(ref - 0.05 * abs(ref), color="green", lw=1, ls="--", label="within 5%")
                shown.append(ref - 0.05 * abs(ref))
        _readable_limits(ax, np.asarray(shown))
    if data.get("title"):
        fig.suptitle(data["title"])
    fig.tight_layout()
    style.legend_below(fig)
    return fig


def _readable_limits(ax, shown: np.ndarray) -> None:
    """At least 0.1 (or 10% of the values' size) of y range round values that nearly coincide.

    One run, or runs that agree, would otherwise be drawn on an axis a few
    millionths wide, with ticks like -0.000134 that suggest a spread there is not.
    """
    if shown.size == 0:
        return
    half = 0.05 * max(1.0, float(np.max(np.abs(shown))))
    if np.ptp(shown) < 2 * half:
        centre = (shown.min() + shown.max()) / 2
        ax.set_ylim(centre - 1.5 * half, centre + 1.5 * half)
    ax.ticklabel_format(axis="y", useOffset=False)


def surface(
    grid: tuple[np.ndarray, np.ndarray],
    values: np.ndarray,
    path: str | os.PathLike,
    names: tuple[str, str] = ("threshold", "focal point (mm)"),
    title: str = "",
    mark: np.ndarray | None = None,
    points: np.ndarray | None = None,
    mark_label: str = "brute-force optimum",
    optimum_value: float | None = None,
    ceiling: float | None = None,
    quantity: str = "mean return",
    ceiling_note: str = "",
) -> Path:
    """A surface over two policy parameters as a heat map (figures 4.2, 4.10, 4.13, 4.16, 4.22).

    The colour scale resolves the top of the surface
    (:func:`~activetouch.experiments.plot_style.top_of_range`; clipping is
    stated on the colour bar). ``mark`` is a point to highlight (star,
    ``mark_label``); with ``optimum_value`` (the optimum's return) a black
    line outlines the grid cells within 5% of it (the criterion of
    :meth:`BruteForce.within`). ``points`` are sampled parameters
    to overlay (e.g. a Bayesian optimiser's trials); the axes take them all
    in, so none hides outside the heat map. ``ceiling`` caps the colour
    scale (e.g. at the best observed return: a model's mean above it is
    extrapolation), ``ceiling_note`` says what it is.
    """
    data = {
        "figure": "surface",
        "title": title,
        "grid": [np.asarray(g).tolist() for g in grid],
        "values": np.asarray(values).tolist(),
        "names": list(names),
        "mark": None if mark is None else np.asarray(mark).tolist(),
        "mark_label": mark_label,
        "points": None if points is None else np.asarray(points).tolist(),
        "optimum_value": optimum_value,
        "ceiling": ceiling,
        "ceiling_note": ceiling_note,
        "quantity": quantity,
    }
    return _write(path, data)


def _draw_surface(data: Data):
    plt = style.pyplot()
    a, b = (np.asarray(g, dtype=float) for g in data["grid"])
    values = np.asarray(data["values"], dtype=float)
    names = data["names"]
    scale = style.top_of_range(values, data.get("ceiling"), data.get("ceiling_note", ""))
    fig, ax = plt.subplots(figsize=(6.4, 4.5))
    im = ax.pcolormesh(
        b, a, values, shading="nearest", cmap="viridis", vmin=scale.vmin, vmax=scale.vmax
    )
    fig.colorbar(
        im, ax=ax, extend=scale.extend, label=scale.label(data.get("quantity", "mean return"))
    )
    value = data.get("optimum_value")
    if value is not None:
        inside = values >= value - 0.05 * abs(value)
        if inside.any():
            from matplotlib.collections import LineCollection

            ax.add_collection(
                LineCollection(
                    _outline(a, b, inside),
                    colors="k",
                    linewidths=1.4,
                    label="within 5% of the optimum",
                )
            )
    x_lo, x_hi, y_lo, y_hi = b.min(), b.max(), a.min(), a.max()
    points = data.get("points")
    if points is not None and len(points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ax.plot(p[:, 1], p[:, 0], "o", ms=3.5, mfc="white", mec="k", mew=0.5, label="trial")
        x_lo, x_hi = min(x_lo, p[:, 1].min()), max(x_hi, p[:, 1].max())
        y_lo, y_hi = min(y_lo, p[:, 0].min()), max(y_hi, p[:, 0].max())
    if data.get("mark") is not None:
        m = data["mark"]
        ax.plot(m[1], m[0], "*", color="red", mec="k", mew=0.6, ms=15, label=data["mark_label"])
    pad_x, pad_y = 0.02 * (x_hi - x_lo), 0.02 * (y_hi - y_lo)
    ax.set_xlim(x_lo - pad_x, x_hi + pad_x)
    ax.set_ylim(y_lo - pad_y, y_hi + pad_y)
    ax.set_facecolor("0.85")
    ax.set_xlabel(style.axis_label(names[1]))
    ax.set_ylabel(style.axis_label(names[0]))
    if data.get("title"):
        ax.set_title(data["title"])
    if ax.get_legend_handles_labels()[0]:
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8, frameon=False
        )
    return fig


def _cell_edges(centres: np.ndarray) -> np.ndarray:
    """The edges of the cells around increasing ``centres`` (as pcolormesh's "nearest")."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.r_[2 * centres[0] - mid[0], mid, 2 * centres[-1] - mid[-1]]


def _outline(a: np.ndarray, b: np.ndarray, inside: np.ndarray) -> list:
    """Line segments round the region of grid cells where ``inside`` (rows ``a``, columns ``b``)."""
    ae, be = _cell_edges(a), _cell_edges(b)
    pad = np.pad(inside, 1, constant_values=False)
    segments = []
    for i, j in zip(*np.nonzero(inside), strict=True):
        y0, y1, x0, x1 = ae[i], ae[i + 1], be[j], be[j + 1]
        for neighbour, segment in (
            (pad[i, j + 1], [(x0, y0), (x1, y0)]),
            (pad[i + 2, j + 1], [(x0, y1), (x1, y1)]),
            (pad[i + 1, j], [(x0, y0), (x0, y1)]),
            (pad[i + 1, j + 2], [(x1, y0), (x1, y1)]),
        ):
            if not neighbour:
                segments.append(segment)
    return segments


def response_surface(
    optimiser, grid: tuple[np.ndarray, np.ndarray], path: str | os.PathLike, **options: Any
) -> Path:
    """The final GP posterior mean of a Bayesian optimiser over a grid, its trials on it (4.10).

    The colour scale stops at the best return the GP was fitted to: a
    posterior mean above it is the model's extrapolation, and the colour
    bar says it is clipped there.
    """
    a, b = (np.asarray(g, dtype=float) for g in grid)
    cells = np.stack(np.meshgrid(a, b, indexing="ij"), axis=-1).reshape(-1, 2)
    mean, _ = optimiser.posterior(cells)
    points = np.asarray(optimiser.X, dtype=float).reshape(-1, 2)
    observed = np.asarray(optimiser.y, dtype=float)
    options.setdefault("mark_label", "recommendation")
    options.setdefault("quantity", "GP posterior mean of the return")
    if observed.size:
        options.setdefault("ceiling", float(observed.max()))
        options.setdefault("ceiling_note", "best observed return; above: extrapolation")
    return surface(
        (a, b),
        np.asarray(mean).reshape(a.size, b.size),
        path,
        mark=optimiser.recommend(),
        points=points if points.size else None,
        **options,
    )


def pareto(
    optimiser,
    path: str | os.PathLike,
    costs: tuple[float, ...] = (1.0, 0.1, 0.01, 0.001),
    title: str = "",
) -> Path:
    """Expected taps against error rate along the learnt Pareto front, the best policy per c marked.

    ``optimiser`` is a :class:`~activetouch.search.curve_bo.ThresholdCurveBO`
    after a run: the front is its model's (posterior means), and the marked
    points are its recommendations :meth:`recommend(c)` for each ``c`` of
    ``costs``, at the taps and error rate its model expects there.
    """
    thetas, taps, error = optimiser.pareto_front()
    every, t_all, e_all = optimiser.tradeoff()
    marks = []
    for c in costs:
        theta = optimiser.recommend(c=c)
        i = int(np.argmin(np.abs(every - theta).sum(axis=1)))
        marks.append(
            {"c": c, "theta": theta.tolist(), "taps": float(t_all[i]), "error": float(e_all[i])}
        )
    data = {
        "figure": "pareto",
        "title": title,
        "taps": taps.tolist(),
        "error": error.tolist(),
        "thetas": thetas.tolist(),
        "marks": marks,
        "param_names": ["threshold", "focal_point"],
    }
    return _write(path, data)


def _draw_pareto(data: Data):
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    taps, error = np.asarray(data["taps"]), np.asarray(data["error"])
    ax.plot(taps, error, "-", color="0.4", lw=1.2, label="Pareto front (GP posterior means)")
    markers = ["o", "s", "^", "D", "v", "P"]
    for k, mark in enumerate(data["marks"]):
        thr, foc = mark["theta"][:2]
        ax.plot(
            mark["taps"],
            mark["error"],
            markers[k % len(markers)],
            ms=8,
            label=f"c = {mark['c']:g}: threshold {thr:.2f}, focal point {foc:.1f} mm",
        )
    ax.set_xlabel("expected decision time (taps)")
    ax.set_ylabel("expected error rate (probability)")
    ax.set_xlim(left=min(1.0, float(taps.min())) - 0.1)
    ax.set_ylim(bottom=-0.01)
    if data.get("title"):
        ax.set_title(data["title"])
    style.legend_outside(ax)
    return fig


def noise_levels(
    task,
    threshold: float,
    focal_points: np.ndarray,
    path: str | os.PathLike,
    rng: np.random.Generator,
    samples: tuple[int, ...] = (1, 10, 100),
) -> Path:
    """Returns along the focal-point axis averaged over 1, 10 and 100 episodes (figure 4.4)."""
    thetas = np.c_[np.full(len(focal_points), threshold), focal_points]
    data: Data = {
        "figure": "noise_levels",
        "threshold": threshold,
        "focal_points": np.asarray(focal_points).tolist(),
        "samples": list(samples),
    }
    for k in samples:
        data[str(k)] = grid_returns(task, thetas, k, rng).mean(axis=1).tolist()
    return _write(path, data)


def _draw_noise_levels(data: Data):
    plt = style.pyplot()
    samples = data.get("samples", [1, 10, 100])
    fig, axes = plt.subplots(
        1, len(samples), figsize=(4 * len(samples), 3.2), sharey=True, squeeze=False
    )
    for ax, k in zip(axes[0], samples, strict=True):
        ax.plot(data["focal_points"], data[str(k)], ".-", ms=3, lw=0.8)
        ax.set_title(f"mean of {k} episode{'s' if k > 1 else ''}")
        ax.set_xlabel(style.axis_label("focal_point"))
    axes[0, 0].set_ylabel(f"return (threshold {data['threshold']:.3g})")
    fig.tight_layout()
    return fig


def contour_trajectory(
    episode, radius: float, path: str | os.PathLike, title: str = "", centre=(0.0, 0.0)
) -> Path:
    """The sensor's path round the disk against its edge (figures 4.20, 4.21, 4.23)."""
    data = {
        "figure": "contour_trajectory",
        "title": title,
        "centre": [float(c) for c in centre],
        "path": np.asarray(episode.path).tolist(),
        "kind": np.asarray(episode.kind).tolist(),
        "radius": radius,
        "taps": episode.taps,
        "active_length": episode.active_length,
        "tracking_error": episode.tracking_error,
    }
    return _write(path, data)


def _draw_contour_trajectory(data: Data):
    plt = style.pyplot()
    centre, radius = data.get("centre", (0.0, 0.0)), data["radius"]
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(
        centre[0] + radius * np.cos(t),
        centre[1] + radius * np.sin(t),
        "b-",
        lw=1,
        label="disk edge",
    )
    p = np.asarray(data["path"], dtype=float).reshape(-1, 2)
    kind = np.asarray(data["kind"])
    ax.plot(p[:, 0], p[:, 1], "k-", lw=0.8, label="sensor path")
    for k, style_, label in (
        ("start", "go", "first tap"),
        ("predict", "r.", "tap after a prediction step"),
        ("correct", "k.", "correction tap"),
    ):
        sel = kind == k
        if sel.any():
            ax.plot(p[sel, 0], p[sel, 1], style_, ms=4, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel(style.axis_label("x"))
    ax.set_ylabel(style.axis_label("y"))
    style.legend_outside(ax)
    if data.get("title"):
        ax.set_title(data["title"])
    ax.text(
        1.02,
        0.0,
        f"N_taps = {data['taps']}\nL_active = {data['active_length']:.0f} mm\n"
        f"E_track = {data['tracking_error']:.1f} mm",
        transform=ax.transAxes,
        fontsize=8,
        va="bottom",
    )
    return fig


_DRAW: dict[str, Callable[[Data], Any]] = {
    "convergence": _draw_convergence,
    "run_boxes": _draw_run_boxes,
    "surface": _draw_surface,
    "noise_levels": _draw_noise_levels,
    "pareto": _draw_pareto,
    "contour_trajectory": _draw_contour_trajectory,
}


def draw(data: Data):
    """The matplotlib Figure of a figure's stored data (the JSON beside its PNG).

    >>> import json, tempfile, numpy as np
    >>> from pathlib import Path
    >>> out = Path(tempfile.mkdtemp()) / "s.png"
    >>> _ = surface((np.arange(3.0), np.arange(4.0)), -np.arange(12.0).reshape(3, 4), out)
    >>> fig = draw(json.loads(out.with_suffix(".json").read_text()))
    >>> fig.axes[0].get_ylabel(), fig.axes[0].get_xlabel()
    ('threshold', 'focal point (mm)')
    """
    kind = data.get("figure")
    if kind not in _DRAW:
        raise ValueError(
            f"figure data names no known figure kind (got {kind!r}; one of {list(_DRAW)})"
        )
    return _DRAW[kind](data)


def redraw(json_path: str | os.PathLike) -> Path:
    """Redraw the PNG beside a figure's stored data (``<name>.json`` -> ``<name>.png``)."""
    json_path = Path(json_path)
    try:
        data = json.loads(json_path.read_text())
        png = json_path.with_suffix(".png")
        return style.save(draw(data), png)
    except (ValueError, KeyError) as exc:
        raise ValueError(f"{json_path}: {exc}") from exc
