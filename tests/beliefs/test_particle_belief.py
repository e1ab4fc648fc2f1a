import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from activetouch.beliefs import (
    AgentState,
    ContinuousVariable,
    DiscreteVariable,
    GridAxis,
    GridBelief,
    ParticleBelief,
    StateSpace,
)

POSITION = ContinuousVariable("position", -40.0, 0.0, resolution=0.4)
ANGLE = ContinuousVariable("angle", 0.0, 360.0, resolution=10.0, periodic=True)
OBJECT = DiscreteVariable("object", [1, 2, 3])


def belief(n=6, seed=0, log_weights=None, space=None):
    space = space or StateSpace([OBJECT, POSITION, ANGLE])
    return ParticleBelief(space, space.sample(n, np.random.default_rng(seed)), log_weights)


def test_uniform_by_default_and_states_are_read_only():
    b = belief()
    np.testing.assert_allclose(b.weights, 1 / 6)
    assert len(b) == 6 and b.ess() == pytest.approx(6.0)
    with pytest.raises(ValueError, match="read-only"):
        b.states["position"][0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        b.log_weights[0] = 0.0


def test_the_callers_arrays_are_neither_shared_nor_frozen():
    x = np.array([-1.0, -2.0])
    b = ParticleBelief(StateSpace([POSITION]), {"position": x})
    x[0] = -3.0  # still writable
    assert b.states["position"][0] == -1.0


def test_update_is_bayes_rule():
    b = belief()
    rng = np.random.default_rng(1)
    post = np.full(6, 1 / 6)
    for _ in range(4):
        lik = rng.uniform(0.01, 1.0, 6)
        b.update(np.log(lik))
        post = post * lik / np.sum(post * lik)
        np.testing.assert_allclose(b.weights, post, rtol=0, atol=1e-13)


def test_thousand_extreme_updates_stay_finite_and_normalised():
    b = belief(n=50)
    rng = np.random.default_rng(2)
    for _ in range(1000):
        b.update(rng.uniform(-2000.0, 0.0, 50))
    assert np.all(np.isfinite(b.log_weights[b.log_weights > -np.inf]))
    assert b.weights.sum() == pytest.approx(1.0, abs=1e-12)
    assert 1.0 <= b.ess() <= 50.0


def test_degenerate_updates_raise_and_leave_the_belief_unchanged():
    b = belief()
    b.update(np.log([1.0, 2, 3, 4, 5, 6]))
    before = b.log_weights.copy()
    with pytest.raises(ValueError, match=r"all log weights are -inf"):
        b.update(np.full(6, -np.inf))
    with pytest.raises(ValueError, match="contains NaN"):
        b.update([0, 0, 0, np.nan, 0, 0])
    with pytest.raises(ValueError, match=r"contains \+inf"):
        b.update([0, 0, 0, np.inf, 0, 0])
    with pytest.raises(ValueError, match=r"expected \(6,\)"):
        b.update(np.zeros(5))
    np.testing.assert_array_equal(b.log_weights, before)
    # -inf on some particles is fine: they are impossible
    b.update([0, -np.inf, 0, 0, 0, 0])
    assert b.weights[1] == 0.0


def test_constructor_errors():
    space = StateSpace([POSITION])
    with pytest.raises(ValueError, match="at least one particle"):
        ParticleBelief(space, {"position": []})
    with pytest.raises(ValueError, match="all log weights are -inf"):
        ParticleBelief(space, {"position": [-1.0]}, [-np.inf])
    with pytest.raises(ValueError, match="the state space has"):
        ParticleBelief(space, {"angle": [1.0]})


@settings(max_examples=60)
@given(arrays(float, st.integers(1, 40), elements=st.floats(-50, 50)))
def test_ess_is_between_one_and_n(log_w):
    b = belief(n=log_w.size, log_weights=log_w)
    assert 1.0 - 1e-9 <= b.ess() <= log_w.size * (1 + 1e-9)


def test_ess_extremes():
    assert belief(n=5, log_weights=[0, -np.inf, -np.inf, -np.inf, -np.inf]).ess() == 1.0
    assert belief(n=5).ess() == pytest.approx(5.0)


def test_marginal_mean_and_covariance_match_hand_computation():
    space = StateSpace([OBJECT, POSITION])
    states = {"object": [1, 3, 3, 2, 3], "position": [-10.0, -20.0, -21.0, -5.0, -19.0]}
    w = np.array([1.0, 2.0, 3.0, 1.0, 3.0])
    b = ParticleBelief(space, states, np.log(w))
    w = w / w.sum()
    np.testing.assert_allclose(b.marginal("object"), [w[0], w[3], w[1] + w[2] + w[4]])
    x = np.array(states["position"])
    assert b.mean()["position"] == pytest.approx(np.dot(w, x))
    assert b.covariance()[0, 0] == pytest.approx(np.cov(x, aweights=w, bias=True))
    with pytest.raises(ValueError, match="continuous variable; use mode"):
        b.marginal("position")
    with pytest.raises(ValueError, match="discrete variable; use marginal"):
        b.mode("object")


def test_circular_mean_and_covariance_cross_zero():
    space = StateSpace([ANGLE, POSITION])
    b = ParticleBelief(space, {"angle": [350.0, 10.0, 0.0], "position": [-1.0, -3.0, -2.0]})
    mean = b.mean()
    assert min(mean["angle"], 360 - mean["angle"]) < 1e-9
    cov = b.covariance()
    assert cov[0, 0] == pytest.approx(200 / 3)  # deviations -10, 10, 0 degrees
    assert cov[0, 1] == pytest.approx((-10 * 1 + 10 * -1) / 3)  # angle and position anti-correlate


@settings(max_examples=40)
@given(
    arrays(float, 8, elements=st.floats(0, 359)),
    arrays(float, 8, elements=st.floats(0.1, 1)),
    st.floats(0, 360),
)
def test_circular_mean_rotates_with_the_particles(angles, w, rotation):
    space = StateSpace([ANGLE])
    a = ParticleBelief(space, {"angle": angles}, np.log(w))
    b = ParticleBelief(space, {"angle": angles + rotation}, np.log(w))
    resultant = abs(np.dot(w, np.exp(1j * np.radians(angles))))
    if resultant > 1e-3 * w.sum():  # the mean of a balanced set is undefined
        expected = ANGLE.wrap(a.mean()["angle"] + rotation)
        assert abs(ANGLE.difference(b.mean()["angle"], expected)) < 1e-6


def test_mode_of_a_tight_cluster_is_its_weighted_mean_not_a_grid_value():
    space = StateSpace([POSITION])
    x = np.array([-19.951, -19.949, -19.953, -30.0])
    w = np.array([1.0, 2.0, 1.0, 0.5])
    b = ParticleBelief(space, {"position": x}, np.log(w))
    estimate, p = b.mode("position")
    assert estimate == pytest.approx(np.dot(w[:3], x[:3]) / w[:3].sum(), abs=1e-12)
    assert p == pytest.approx(4 / 4.5)


def test_mode_picks_the_heavier_of_two_modes_and_reports_its_window_mass():
    space = StateSpace([POSITION])
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(-30, 0.05, 300), rng.normal(-10, 0.05, 700)])
    b = ParticleBelief(space, {"position": x})
    estimate, p = b.mode("position")
    assert abs(estimate + 10) < 0.02
    assert p == pytest.approx(0.7, abs=1e-12)  # the whole cluster lies within +-0.2 mm


def test_mode_of_a_gaussian_sample_finds_its_centre():
    space = StateSpace([ContinuousVariable("position", -10, 10, resolution=0.5)])
    rng = np.random.default_rng(4)
    b = ParticleBelief(space, {"position": rng.normal(3.0, 1.0, 20000)})
    estimate, p = b.mode("position")
    assert abs(estimate - 3.0) < 0.15
    # N(0, 1) mass within +-0.25 is 0.197; the estimate sits at most 0.15 off the peak
    assert 0.18 < p < 0.21


def test_mode_wraps_round_a_periodic_variable():
    space = StateSpace([ANGLE])
    b = ParticleBelief(space, {"angle": [357.0, 359.0, 1.0, 3.0, 180.0]})
    estimate, p = b.mode("angle")
    assert min(estimate, 360 - estimate) < 1e-9
    assert p == pytest.approx(0.8)


def test_mode_of_all_weight_on_one_particle_survives_rounding_at_the_window_edge():
    # x + 0.2 - x rounds to just over 0.2 here, so a window found by distance from its
    # centre would miss the only weighted particle (0 / 0 in the mean-shift)
    x = -39.86537765953696
    b = ParticleBelief(StateSpace([POSITION]), {"position": [x, -2.8]}, [0.0, -np.inf])
    assert b.mode("position") == (x, 1.0)


def mask_mean_shift(b: ParticleBelief, name: str) -> tuple[float, float]:
    """mode()'s mean-shift with windows as boolean masks over all particles (the periodic
    path's way, which the non-periodic path's binary searches must reproduce)."""
    var = b.space[name]
    x, w, half = b.states[name], b.weights, var.resolution / 2
    order, right = ParticleBelief._window_ranks(var, x)
    m, inside = ParticleBelief._densest_window(var, x, w, order, right)
    for _ in range(100):
        m = float(m + np.dot(w[inside], x[inside] - m) / w[inside].sum())
        now = (x - m >= -half) & (x - m < half)
        if np.array_equal(now, inside) or not np.any(w[now] > 0):
            break
        inside = now
    return m, float(min(np.sum(w[inside]), 1.0))


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(1, 400),
    spread=st.sampled_from([0.01, 0.3, 5.0, 40.0]),
    digits=st.sampled_from([1, 2, 8]),
    scale=st.sampled_from([0.1, 3.0, 30.0]),
    seed=st.integers(0, 2**32 - 1),
)
def test_mode_finds_the_mask_mean_shifts_numbers_bit_for_bit(n, spread, digits, scale, seed):
    # clusters, repeated values (rounding) and zero weights: the runs of sorted particles
    # that the binary searches find are the masks' members
    rng = np.random.default_rng(seed)
    x = np.round(rng.normal(-20.0, spread, n), digits)
    lw = rng.normal(0.0, scale, n)
    lw[rng.random(n) < 0.3] = -np.inf
    lw[rng.integers(n)] = 0.0
    b = ParticleBelief(StateSpace([POSITION]), {"position": x}, lw)
    got, expected = b.mode("position"), mask_mean_shift(b, "position")
    assert np.array(got).tobytes() == np.array(expected).tobytes()


def test_a_resolution_covering_the_circle_gives_the_mean_with_certainty():
    space = StateSpace([ContinuousVariable("angle", 0.0, 360.0, resolution=400.0, periodic=True)])
    b = ParticleBelief(space, {"angle": [10.0, 20.0]})
    assert b.mode("angle") == (pytest.approx(15.0), 1.0)


def test_summary_on_grid_particles_equals_the_grid_summary():
    # One particle per cell of a position x object grid, weighted by the cell's probability:
    # with resolution = grid spacing the particle summary is the grid summary.
    positions = np.arange(-10.0, 10.5, 1.0)
    rng = np.random.default_rng(5)
    p = rng.dirichlet(np.ones(positions.size * 3)).reshape(positions.size, 3)
    grid = GridBelief([GridAxis("position", positions), GridAxis("object", [1, 2, 3])], np.log(p))
    space = StateSpace([ContinuousVariable("position", -10.5, 10.5, resolution=1.0), OBJECT])
    pos, obj = np.meshgrid(positions, [1.0, 2.0, 3.0], indexing="ij")
    b = ParticleBelief(space, {"position": pos.ravel(), "object": obj.ravel()}, np.log(p.ravel()))
    s, g = b.summary(4), grid.summary(4)
    assert isinstance(s, AgentState) and s.step == 4
    assert s.estimate["object"] == g.estimate["object"]
    assert s.estimate["position"] == pytest.approx(g.estimate["position"], abs=1e-12)
    for name in ("object", "position"):
        assert s.probability[name] == pytest.approx(g.probability[name], abs=1e-12)


def test_condition_and_take():
    space = StateSpace([OBJECT, POSITION])
    states = {"object": [1, 2, 2, 3], "position": [-1.0, -2.0, -3.0, -4.0]}
    b = ParticleBelief(space, states, np.log([1.0, 1.0, 3.0, 1.0]))
    c = b.condition(object=2)
    np.testing.assert_array_equal(c.states["position"], [-2.0, -3.0])
    np.testing.assert_allclose(c.weights, [0.25, 0.75])
    assert c.mean()["position"] == pytest.approx(-2.75)
    with pytest.raises(ValueError, match="no particle has"):
        ParticleBelief(space, {"object": [1], "position": [0.0]}).condition(object=3)
    with pytest.raises(ValueError, match="continuous variable"):
        b.condition(position=-1.0)
    t = b.take([2, 2, 0])
    np.testing.assert_array_equal(t.states["position"], [-3.0, -3.0, -1.0])
    np.testing.assert_allclose(t.weights, 1 / 3)
    with pytest.raises(ValueError, match=r"indices must be in \[0, 4\)"):
        b.take([4])
    copy = b.copy()
    copy.update(np.log([5.0, 1, 1, 1]))
    assert b.weights[0] == pytest.approx(1 / 6)
