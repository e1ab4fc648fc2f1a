"""Every figure-writing function, on small data: units on the axes, a legend entry for every
marker kind, integer ticks for counts, heat maps whose colours resolve the top of the data."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from matplotlib.collections import PathCollection, QuadMesh

from activetouch.experiments import plots
from activetouch.experiments.plot_style import (
    axis_label,
    colour_limits_resolve_top,
    top_of_range,
)
from activetouch.experiments.study import curves_figure, load_summary


def redrawn(path):
    """The figure as it was saved: drawn again from the data stored beside the PNG."""
    assert path.stat().st_size > 5000
    return plots.draw(json.loads(path.with_suffix(".json").read_text()))


def legend_texts(fig) -> set[str]:
    legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
    return {t.get_text() for leg in legends if leg is not None for t in leg.get_texts()}


def marker_artists(ax):
    """Artists that draw markers (points, stars) or lines of data, not axes furniture."""
    for line in ax.get_lines():
        if len(line.get_xdata()) and line.get_label() and not line.get_label().startswith("_"):
            yield line
        elif len(line.get_xdata()) > 2 and line.get_marker() not in ("None", "", None):
            yield line
    yield from (c for c in ax.collections if isinstance(c, PathCollection))


def assert_every_marker_kind_in_a_legend(fig):
    texts = legend_texts(fig)
    for ax in fig.axes:
        for artist in marker_artists(ax):
            label = artist.get_label()
            assert not label.startswith("_"), f"unlabelled {artist} on {ax.get_title()!r}"
            assert label in texts, f"{label!r} is in no legend ({sorted(texts)})"


def assert_legends_outside(fig):
    """No legend overlaps the area where its axes draw data."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:
            box = legend.get_window_extent(renderer)
            area = ax.get_window_extent(renderer)
            assert box.x0 >= area.x1 or box.y1 <= area.y0, f"legend over {ax.get_title()!r}"


def assert_heat_map_resolves_its_top(fig, values):
    (mesh,) = [c for c in fig.axes[0].collections if isinstance(c, QuadMesh)]
    vmin, vmax = mesh.norm.vmin, mesh.norm.vmax
    assert colour_limits_resolve_top(values, vmin, vmax)
    colour_bar = fig.axes[-1].get_ylabel()
    if vmin > np.min(values):
        assert f"clipped below at {vmin:.3g}" in colour_bar
    if vmax < np.max(values):
        assert f"clipped above at {vmax:.3g}" in colour_bar
    return vmin, vmax, colour_bar


def integer_ticks(axis) -> bool:
    ticks = [t for t in axis.get_majorticklocs() if axis.get_view_interval()[0] <= t]
    return bool(ticks) and all(float(t).is_integer() for t in ticks)


def test_labels_carry_the_dissertation_names_and_units():
    assert axis_label("focal_point") == axis_label("focal point") == "focal point (mm)"
    assert axis_label("offset") == "offset (deg)" and axis_label("threshold") == "threshold"
    assert axis_label("speed (mm/s)") == "speed (mm/s)"


@settings(max_examples=200, deadline=None)
@given(
    hnp.arrays(
        float,
        st.integers(2, 60),
        elements=st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False),
    ),
    st.floats(0.0, 1.0),
)
def test_top_of_range_resolves_the_top_tenth_of_any_surface(values, ceiling_quantile):
    assume(np.ptp(values) > 1e-6)
    scale = top_of_range(values)
    assert colour_limits_resolve_top(values, scale.vmin, scale.vmax)
    assert scale.vmax == values.max() and scale.clipped_below == (scale.vmin > values.min())
    ceiling = float(np.quantile(values, ceiling_quantile))
    assume(ceiling - values.min() > 1e-6)
    capped = top_of_range(values, ceiling=ceiling)
    assert capped.vmax == ceiling and capped.clipped_above == (values.max() > ceiling)
    assert colour_limits_resolve_top(values, capped.vmin, capped.vmax)


def test_top_of_range_clips_a_long_tail_and_says_so():
    values = -np.random.default_rng(0).lognormal(0.0, 1.5, 300)  # bad cells, as on figure 4.2
    scale = top_of_range(values, ceiling=np.quantile(values, 0.9), above_note="best observed")
    assert scale.clipped_below and scale.clipped_above and scale.extend == "both"
    assert scale.label("return").splitlines() == [
        "return",
        f"clipped below at {scale.vmin:.3g}",
        f"clipped above at {scale.vmax:.3g}",
        "(best observed)",
    ]


def test_curvature_like_surface_resolves_the_ridge_and_marks_the_optimum(tmp_path):
    # Figure 4.2's shape: one-tap plateau and optimum at -0.2 to -0.45, cells down to -5.8
    a, b = np.linspace(0.0, 1.0, 6), np.linspace(-40.0, 0.0, 8)
    values = -0.2 - 5.6 * np.abs(a[:, None] - 0.4) ** 2 * (1 + np.abs(b[None, :] + 20) / 5)
    path = plots.surface(
        (a, b),
        values,
        tmp_path / "surface.png",
        names=("threshold", "focal_point"),
        mark=np.array([0.4, -20.0]),
        optimum_value=-0.2,
        points=np.array([[0.01, -39.0], [0.5, -10.0]]),  # one below the grid's first row
    )
    fig = redrawn(path)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("focal point (mm)", "threshold")
    vmin, vmax, _ = assert_heat_map_resolves_its_top(fig, values)
    assert vmax == pytest.approx(-0.2) and vmin >= -0.2 - 0.4 * (5.6 * 0.36 * 5)
    # every trial inside the axes, none beyond the parameter range by more than a margin
    assert ax.get_ylim()[0] < 0.01 and ax.get_ylim()[1] <= 1.05
    assert {"brute-force optimum", "trial", "within 5% of the optimum"} <= legend_texts(fig)
    assert_every_marker_kind_in_a_legend(fig)
    assert_legends_outside(fig)


def test_response_surface_does_not_colour_the_models_extrapolation(tmp_path):
    from activetouch.search import Bounds
    from activetouch.search.bayesopt import BayesOpt

    bo = BayesOpt(Bounds([0.0, -40.0], [1.0, 0.0]), acquisition="ucb", n_init=9, rng=0)
    for _ in range(12):
        x = bo.ask()
        bo.tell(x, -0.2 - ((x[:, 0] - 0.4) ** 2) - ((x[:, 1] + 20.0) / 40.0) ** 2)
    grid = (np.linspace(0.0, 1.0, 5), np.linspace(-40.0, 0.0, 6))
    path = plots.response_surface(bo, grid, tmp_path / "gp.png", names=("threshold", "offset"))
    fig = redrawn(path)
    values = np.asarray(json.loads(path.with_suffix(".json").read_text())["values"])
    mesh = next(c for c in fig.axes[0].collections if isinstance(c, QuadMesh))
    assert mesh.norm.vmax <= bo.y.max() + 1e-12  # no colour above the best observed return
    assert colour_limits_resolve_top(values, mesh.norm.vmin, mesh.norm.vmax)
    assert "GP posterior mean" in fig.axes[-1].get_ylabel()
    assert fig.axes[0].get_xlabel() == "offset (deg)"
    assert {"recommendation", "trial"} <= legend_texts(fig)
    assert_every_marker_kind_in_a_legend(fig)


def test_convergence_has_integer_trials_and_legends_beside_the_points(tmp_path):
    rng = np.random.default_rng(0)
    trial = np.repeat(np.arange(10), 3)
    result = SimpleNamespace(
        trial=trial,
        thetas=np.c_[rng.uniform(0, 1, 30), rng.uniform(-40, 0, 30)],
        returns=-rng.uniform(0.2, 2.0, (30, 2)),
        recommendations=np.c_[np.linspace(0.5, 0.4, 10), np.linspace(-30, -20, 10)],
    )
    fig = redrawn(plots.convergence(result, ["threshold", "focal_point"], tmp_path / "c.png"))
    assert [ax.get_ylabel() for ax in fig.axes] == ["return", "threshold", "focal point (mm)"]
    assert fig.axes[-1].get_xlabel() == "trial"
    assert integer_ticks(fig.axes[-1].xaxis)
    assert_every_marker_kind_in_a_legend(fig)
    assert_legends_outside(fig)


def test_one_run_per_optimiser_shows_its_points_and_labels(tmp_path):
    summary = SimpleNamespace(
        param_names=("threshold", "focal_point"),
        returns=lambda: np.array([-0.25]),
        recommendations=lambda: np.array([[0.35, -21.0]]),
    )
    optimum = SimpleNamespace(theta=np.array([0.37, -21.5]), value=-0.213)
    fig = redrawn(plots.run_boxes({"bayes-ucb": summary}, tmp_path / "runs.png", optimum))
    assert [ax.get_ylabel() for ax in fig.axes] == ["threshold", "focal point (mm)", "return"]
    for ax in fig.axes:
        (point,) = [line for line in ax.get_lines() if line.get_label() == "run"]
        assert len(point.get_ydata()) == 1
        # one run is not drawn on an axis a few millionths wide
        low, high = ax.get_ylim()
        assert high - low >= 0.1 and low < point.get_ydata()[0] < high
    assert {"run", "brute-force optimum", "within 5%"} <= legend_texts(fig)
    assert_every_marker_kind_in_a_legend(fig)


def test_contour_trajectory_names_every_tap_kind(tmp_path):
    t = np.linspace(0, np.pi, 7)
    episode = SimpleNamespace(
        path=np.c_[54 * np.cos(t), 54 * np.sin(t)],
        kind=np.array(["start", "predict", "correct", "predict", "correct", "predict", "correct"]),
        taps=7,
        active_length=12.0,
        tracking_error=1.5,
    )
    fig = redrawn(plots.contour_trajectory(episode, 54.0, tmp_path / "contour.png"))
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (mm)", "y (mm)")
    assert_every_marker_kind_in_a_legend(fig)
    assert_legends_outside(fig)


def test_noise_levels_label_the_focal_point_in_mm(tmp_path):
    # a stand-in objective: the figure, not the simulator, is under test
    task = SimpleNamespace(
        objective=lambda theta, rng: -0.2 - abs(theta[1] + 20) / 40 - rng.random()
    )
    path = plots.noise_levels(
        task, 0.37, np.linspace(-40, 0, 5), tmp_path / "n.png", np.random.default_rng(0), (1, 3)
    )
    fig = redrawn(path)
    assert [ax.get_xlabel() for ax in fig.axes] == ["focal point (mm)"] * 2
    assert fig.axes[0].get_ylabel().startswith("return")


def test_benchmark_curves_label_their_axes_and_keep_legends_off_the_data(tmp_path):
    from activetouch.experiments.study import Budget, Case, run_case, save

    budget = Budget(stochastic=20, bo_init=4, bo_trials=2)
    results = [run_case(Case(o, "branin"), 0, budget) for o in ("xnes", "bayes-ei")]
    paths = save(results, tmp_path)
    fig = curves_figure(load_summary(paths["json"]))
    assert [ax.get_title() for ax in fig.axes] == ["branin: stochastic", "branin: Bayesian"]
    assert all(ax.get_xlabel().startswith("trial") for ax in fig.axes)
    assert "optimum" in fig.axes[0].get_ylabel()
    assert_every_marker_kind_in_a_legend(fig)
    assert_legends_outside(fig)


def test_redraw_needs_a_figure_kind(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"grid": [[0, 1], [0, 1]]}))
    with pytest.raises(ValueError, match=r"old\.json.*no known figure kind"):
        plots.redraw(path)


def appendix_b():
    """benchmarks/appendix_b.py as a module (the benchmarks are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "appendix_b.py"
    spec = importlib.util.spec_from_file_location("appendix_b", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("period", [None, 360.0])
def test_particle_figures_name_their_axes_and_every_marker_kind(tmp_path, monkeypatch, period):
    b = appendix_b()
    # the figure is checked as drawn; writing the large PNG (seconds under load) adds nothing
    monkeypatch.setattr(b.style, "save", lambda fig, path: path)
    rng = np.random.default_rng(0)
    task = SimpleNamespace(where_name="position", what_name="what", what_period=period)
    classes = period is None
    snapshots, truths = [], []
    for i, n in enumerate((400, 30, 30)):
        what = rng.integers(0, 5, n).astype(float) if classes else rng.uniform(0, 360, n)
        states = {"position": rng.uniform(-40, 0, n) / (1 + 20 * i), "what": what}
        snapshots.append((states, np.arange(n) < (3 if i else 0)))
        truths.append({"position": -0.5, "what": 2.0})
    stored = tmp_path / "particles.npz"
    b.save_particles(task, snapshots, truths, stored)
    fig = b.plot_particles(stored, tmp_path / "particles.png", "B.2")
    panels = [ax for ax in fig.axes if ax.get_title().startswith("(")]
    assert [ax.get_title().split(")")[0] for ax in panels] == ["(a", "(b", "(c"]
    assert {ax.get_xlabel() for ax in fig.axes[3:6]} == {"position (mm)"}
    assert (
        panels[0]
        .get_ylabel()
        .startswith("cylinder, diameter (mm)" if classes else "edge angle (deg)")
    )
    texts = {t.get_text() for leg in fig.legends for t in leg.get_texts()}
    assert texts == {
        "sampled particle",
        "resampled and moved particle",
        "respawned particle",
        "true state",
    }
    assert not [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def test_pareto_front_labels_taps_and_error_and_marks_each_cost(tmp_path):
    from activetouch.search import Bounds
    from activetouch.search.curve_bo import ThresholdCurveBO
    from activetouch.tasks.threshold_curves import ThresholdCurves

    # 30 episodes whose MAP probability climbs by a focal-point-dependent step per tap
    rng = np.random.default_rng(0)
    opt = ThresholdCurveBO(Bounds([0.01, -40.0], [0.999, 0.0]), rng=0, n_init=2, candidates=21)
    for _ in range(30):
        x = opt.ask()
        rate = 0.35 - abs(x[0, 1] + 20.0) / 100
        p = np.minimum(0.2 + rate * np.arange(1, 11), 0.99)[None, :]
        ok = rng.random((1, 10)) < 0.6 + 0.4 * np.arange(10) / 10
        taps = int(np.argmax(p[0] >= 0.6)) + 1
        opt.observe(ThresholdCurves.from_trajectories(p, ok, [taps], 50))
        opt.tell(x, np.array([-0.1 * taps]))
    fig = redrawn(plots.pareto(opt, tmp_path / "pareto.png", costs=(1.0, 0.01)))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "expected decision time (taps)"
    assert ax.get_ylabel() == "expected error rate (probability)"
    texts = legend_texts(fig)
    assert "Pareto front (GP posterior means)" in texts
    assert sum(t.startswith("c = ") for t in texts) == 2
    _, taps, error = opt.pareto_front()
    assert np.all(np.diff(taps) >= 0) and np.all(np.diff(error) < 0)
    assert_legends_outside(fig)
