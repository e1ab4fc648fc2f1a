import numpy as np
import pytest
from filterpy.kalman import KalmanFilter as FilterpyKalman

from activetouch.actions import Move
from activetouch.beliefs import (
    AgentState,
    ContinuousVariable,
    DiscreteVariable,
    ParticleBelief,
    StateSpace,
)
from activetouch.estimators import (
    FunctionGaussianLikelihood,
    GaussianLikelihood,
    HistogramFilter,
    MotionModel,
    ParticleFilter,
    StateEstimator,
    Translation,
)
from activetouch.policies import ActiveFocal
from activetouch.tasks import ToyWorld, run_episode

LINE = StateSpace([ContinuousVariable("position", -10.0, 10.0, resolution=0.5)])


def identity(variance=1.0):
    return FunctionGaussianLikelihood(lambda s: s["position"][:, None], variance)


def line_filter(n=500, respawn=0.1, motion=None, **kw):
    return ParticleFilter(LINE, identity(**kw), motion or Translation("position"), n, respawn)


def test_matches_the_exact_kalman_posterior_on_a_linear_gaussian_system():
    """50 steps of x' = x + u + N(0, q(u)), z = x + N(0, 1), from a N(0, 4) prior.

    The particle filter's posterior mean and variance are compared with
    filterpy's Kalman filter at every step. Tolerances come from Monte Carlo
    theory: a filter of n particles estimates the mean with error
    ~ N(0, c P / n) and the variance with relative error ~ N(0, 2 c' / n),
    where c, c' >= 1 are inflation factors from resampling, estimated from
    the pooled errors of independent replicas. We require the inflation to
    be modest (an efficient filter) and the replica-averaged error at every
    step to be within 5 standard errors of zero (an unbiased one).
    """
    steps, n, replicas, r, m0, p0 = 50, 4000, 10, 1.0, 0.0, 4.0
    motion = Translation("position", noise_scale=0.2, noise_offset=1.0)
    space = StateSpace([ContinuousVariable("position", -100.0, 100.0, resolution=0.5)])
    rng = np.random.default_rng(2024)
    moves = rng.uniform(-3.0, 3.0, steps)
    x = rng.normal(m0, np.sqrt(p0))
    zs = []
    for t in range(steps):
        if t:
            x += moves[t] + rng.normal(0.0, motion.noise_scale * (abs(moves[t]) + 1.0))
        zs.append(x + rng.normal(0.0, np.sqrt(r)))

    kf = FilterpyKalman(dim_x=1, dim_z=1)
    kf.x, kf.P, kf.R = np.array([[m0]]), p0 * np.eye(1), r * np.eye(1)
    kf.F, kf.H, kf.B = np.eye(1), np.eye(1), np.eye(1)
    kf_mean, kf_var = np.empty(steps), np.empty(steps)
    for t in range(steps):
        if t:
            q = motion.transition_moments(Move({"position": moves[t]}))[1]["position"]
            kf.Q = q * np.eye(1)
            kf.predict(u=moves[t])
        kf.update(zs[t])
        kf_mean[t], kf_var[t] = kf.x[0, 0], kf.P[0, 0]

    pf_mean, pf_var = np.empty((replicas, steps)), np.empty((replicas, steps))
    for i in range(replicas):
        f = ParticleFilter(
            space,
            identity(r),
            motion,
            n_particles=n,
            respawn=0.0,
            prior=lambda k, g: {"position": g.normal(m0, np.sqrt(p0), k)},
        )
        f.reset(np.random.default_rng(i))
        for t in range(steps):
            if t:
                f.predict(Move({"position": moves[t]}))
            f.update([zs[t]])
            pf_mean[i, t] = f.belief.mean()["position"]
            pf_var[i, t] = f.belief.covariance()[0, 0]

    z_mean = (pf_mean - kf_mean) / np.sqrt(kf_var / n)
    z_var = (pf_var / kf_var - 1.0) / np.sqrt(2.0 / n)
    for z in (z_mean, z_var):
        inflation = np.mean(z**2)
        assert 0.3 < inflation < 10.0
        assert np.all(np.abs(z.mean(axis=0)) < 5 * np.sqrt(inflation / replicas))


def test_identifies_toy_objects_as_often_as_the_histogram_filter():
    world = ToyWorld()
    space = StateSpace(
        [
            ContinuousVariable("position", -20.0, 20.0, resolution=1.0),
            DiscreteVariable("object", [0, 1, 2]),
        ]
    )
    model = FunctionGaussianLikelihood(
        lambda s: world.mean(s["position"], s["object"]), world.noise**2
    )
    # The world snaps the sensor to its 1 mm grid; the motion noise covers that rounding.
    particle = ParticleFilter(space, model, Translation("position", 0.1, 2.0))
    histogram = HistogramFilter(world.axes, world.exact_likelihood())
    episodes = 300
    accuracy, position_error = {}, {}
    for name, estimator in [("particle", particle), ("histogram", histogram)]:
        rng = np.random.default_rng(11)
        runs = [
            run_episode(world, estimator, ActiveFocal(0.95, 0.0), rng, max_steps=20)
            for _ in range(episodes)
        ]
        accuracy[name] = np.mean([e.correct for e in runs])
        position_error[name] = np.median(
            [abs(e.states[-1].estimate["position"] - e.true_states[-1]["position"]) for e in runs]
        )
    # two accuracies near 0.95 from 300 episodes each: the sd of their difference is 0.018
    assert accuracy["particle"] >= accuracy["histogram"] - 0.06
    assert accuracy["particle"] > 0.85
    assert position_error["particle"] < 0.5


def test_first_update_weights_the_prior_particles_and_predict_resamples_then_moves():
    f = line_filter(n=1000, respawn=0.1, variance=0.01)
    assert isinstance(f, StateEstimator)
    f.reset(np.random.default_rng(0))
    prior = f.belief.states["position"].copy()
    f.update([5.0])
    np.testing.assert_array_equal(f.belief.states["position"], prior)  # nothing resampled
    assert f.belief.ess() < 100
    f.predict(Move({"position": 0.0}))  # a noise-free model: copies stay exact
    after = f.belief.states["position"]
    assert len(f.belief) == 1000 and f.belief.ess() == pytest.approx(1000)
    kept, fresh = after[:900], after[900:]
    assert np.all(np.isin(kept, prior)) and np.all(np.abs(kept - 5.0) < 0.5)
    assert not np.any(np.isin(fresh, prior))
    # the 100 respawned particles are uniform over [-10, 10]: ~90 land outside [4, 6]
    outside = np.sum(np.abs(fresh - 5.0) > 1.0)
    assert 75 <= outside <= 100 and fresh.min() >= -10.0 and fresh.max() < 10.0
    f.update([5.0])
    assert f.summary().step == 2


def two_clusters(n_particles, initial_particles=None):
    """A filter whose prior puts half the particles at -5 mm and half at 5 mm, in that order."""
    return ParticleFilter(
        LINE,
        identity(),
        Translation("position"),
        n_particles=n_particles,
        respawn=0.1,
        prior=lambda n, g: {"position": np.repeat([-5.0, 5.0], n // 2)},
        initial_particles=initial_particles,
    )


def test_respawning_keeps_the_resampled_proportions():
    # Two equally weighted clusters, stored one after the other: the particles kept
    # beside the respawned ones must still split evenly between them.
    f = two_clusters(500)
    counts = []
    for seed in range(20):
        f.reset(np.random.default_rng(seed))
        f.predict(Move({"position": 0.0}))
        counts.append(np.sum(f.belief.states["position"][:450] == -5.0))
    # hypergeometric: sd of the count is 3.4 per draw, 0.8 over 20 draws
    assert abs(np.mean(counts) - 225) < 4


def test_respawned_marks_the_uniform_draws_of_the_last_resampling():
    f = two_clusters(200, initial_particles=400)
    f.reset(np.random.default_rng(2))
    assert f.respawned.shape == (400,) and not f.respawned.any()
    f.predict(Move({"position": 0.0}))
    x, fresh = f.belief.states["position"], f.respawned
    assert fresh.shape == (200,) and fresh.sum() == 20
    assert np.all(np.isin(x[~fresh], [-5.0, 5.0])) and not np.any(np.isin(x[fresh], [-5.0, 5.0]))
    with pytest.raises(ValueError, match="read-only"):
        f.respawned[0] = True


def test_a_larger_first_draw_is_resampled_down_to_n_particles():
    f = ParticleFilter(
        LINE, identity(0.01), Translation("position", 0.01), 500, initial_particles=5000
    )
    f.reset(np.random.default_rng(6))
    assert len(f.belief) == 5000
    f.update([3.0])
    # a N(3, 0.1^2) posterior over 20 mm: ESS ~ 2 sqrt(pi) 0.1 / 20 n = 89 of 5000 (9 of 500)
    assert f.belief.ess() > 40
    f.predict(Move({"position": 0.0}))
    assert len(f.belief) == 500
    f.update([3.0])
    assert abs(f.summary().estimate["position"] - 3.0) < 0.02
    with pytest.raises(ValueError, match=r"initial_particles must be >= n_particles \(500\)"):
        ParticleFilter(LINE, identity(), Translation("position"), 500, initial_particles=100)


def test_predict_moves_resampled_particles_with_the_motion_model():
    f = line_filter(n=400, respawn=0.0, variance=0.01)
    f.reset(np.random.default_rng(1))
    f.update([2.0])
    mean_before = f.belief.mean()["position"]
    f.predict(Move({"position": -3.0}))
    assert f.belief.mean()["position"] == pytest.approx(mean_before - 3.0, abs=0.02)


class Turn(MotionModel):
    """Rotates the angle by the move's "angle" entry, with no noise."""

    def move(self, states, action, rng):
        return {**states, "angle": np.asarray(states["angle"]) + action.get("angle")}


def test_periodic_variables_are_wrapped_after_a_move():
    space = StateSpace([ContinuousVariable("angle", 0.0, 360.0, resolution=10.0, periodic=True)])
    model = FunctionGaussianLikelihood(
        lambda s: np.stack([np.cos(np.radians(s["angle"])), np.sin(np.radians(s["angle"]))], 1),
        0.01,
    )
    f = ParticleFilter(space, model, Turn(), n_particles=300, respawn=0.0)
    f.reset(np.random.default_rng(2))
    f.update([np.cos(np.radians(350.0)), np.sin(np.radians(350.0))])
    f.predict(Move({"angle": 20.0}))
    angles = f.belief.states["angle"]
    assert angles.min() >= 0.0 and angles.max() < 360.0
    estimate, p = f.belief.mode("angle")
    assert abs(space["angle"].difference(estimate, 10.0)) < 3.0 and p > 0.8


def test_degenerate_weights_and_bad_observations_raise_and_keep_the_belief():
    f = line_filter(variance=1e-4)
    f.reset(np.random.default_rng(3))
    f.update([0.0])
    before = f.belief.log_weights.copy()
    with pytest.raises(ValueError, match="NaN or infinite"):
        f.update([np.nan])
    impossible = ParticleFilter(
        LINE,
        FunctionGaussianLikelihood(lambda s: s["position"][:, None], 1.0),
        Translation("position"),
    )
    impossible.observation_model.log_likelihood = lambda z, s: np.full(500, -np.inf)
    impossible.reset(np.random.default_rng(3))
    with pytest.raises(ValueError, match=r"every particle has zero weight"):
        impossible.update([0.0])
    impossible.observation_model.log_likelihood = lambda z, s: np.full(500, np.nan)
    with pytest.raises(ValueError, match="log-likelihood contains NaN"):
        impossible.update([0.0])
    impossible.observation_model.log_likelihood = lambda z, s: np.zeros(3)
    with pytest.raises(ValueError, match=r"returned shape \(3,\); expected \(500,\)"):
        impossible.update([0.0])
    np.testing.assert_array_equal(f.belief.log_weights, before)
    assert impossible.summary().step == 0


def test_construction_and_lifecycle_errors():
    discrete = GaussianLikelihood.from_moments(np.zeros((2, 1)), np.ones((2, 1)))
    with pytest.raises(ValueError, match="continuous observation model"):
        ParticleFilter(LINE, discrete, Translation("position"))
    with pytest.raises(TypeError, match="MotionModel"):
        ParticleFilter(LINE, identity(), "translation")
    with pytest.raises(TypeError, match="StateSpace"):
        ParticleFilter([LINE["position"]], identity(), Translation("position"))
    with pytest.raises(ValueError, match="n_particles"):
        line_filter(n=0)
    with pytest.raises(ValueError, match=r"respawn must be a fraction in \[0, 1\)"):
        line_filter(respawn=1.0)
    with pytest.raises(ValueError, match="unknown resampling 'residual'"):
        ParticleFilter(LINE, identity(), Translation("position"), resampling="residual")
    f = line_filter()
    with pytest.raises(RuntimeError, match="call reset"):
        f.update([0.0])
    with pytest.raises(RuntimeError, match="call reset"):
        f.predict(Move({"position": 1.0}))
    with pytest.raises(TypeError, match=r"numpy\.random\.Generator"):
        f.reset()
    wrong = ParticleFilter(
        LINE, identity(), Translation("position"), prior=lambda n, g: {"position": np.zeros(3)}
    )
    with pytest.raises(ValueError, match="the prior drew 3 particles; expected 500"):
        wrong.reset(np.random.default_rng(0))


def test_same_seed_same_particles_and_a_custom_prior():
    a, b = line_filter(), line_filter()
    for f in (a, b):
        f.reset(np.random.default_rng(9))
        f.update([1.0])
        f.predict(Move({"position": 1.0}))
        f.update([2.0])
    np.testing.assert_array_equal(a.belief.states["position"], b.belief.states["position"])
    np.testing.assert_array_equal(a.belief.log_weights, b.belief.log_weights)
    pinned = ParticleFilter(
        LINE, identity(), Translation("position"), 20, prior=lambda n, g: {"position": np.ones(n)}
    )
    pinned.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(pinned.belief.states["position"], 1.0)


def test_summary_is_the_belief_summary():
    f = line_filter(variance=0.01)
    f.reset(np.random.default_rng(4))
    f.update([-3.0])
    s = f.summary()
    assert isinstance(s, AgentState) and isinstance(f.belief, ParticleBelief)
    assert s == f.belief.summary(1)
    # posterior N(-3, 0.1^2): all but a sliver of the mass within +-0.25 mm of the estimate
    assert abs(s.estimate["position"] + 3.0) < 0.05 and s.probability["position"] > 0.95


def test_a_fixed_prior_is_drawn_once_and_its_first_update_equals_a_fresh_one():
    from activetouch.estimators import NeuralGaussianLikelihood

    x = np.linspace(-10, 10, 81)
    model = NeuralGaussianLikelihood(LINE, hidden_sizes=(8,), max_iterations=200)
    model.fit({"position": x}, np.stack([np.sin(x / 3), x / 10], 1), np.random.default_rng(0))
    model.variance = 1e-3
    fixed = ParticleFilter(LINE, model, Translation("position", 0.01), 200, fixed_prior=7)
    drawn = LINE.sample(200, np.random.default_rng(7))
    plain = ParticleFilter(
        LINE, model, Translation("position", 0.01), 200, prior=lambda n, r: drawn
    )
    z = model.mean_observation({"position": np.array([2.5])})[0]
    for seed in (1, 2):  # every reset starts from the same prior, whatever its Generator
        fixed.reset(np.random.default_rng(seed))
        plain.reset(np.random.default_rng(seed))
        np.testing.assert_array_equal(fixed.belief.states["position"], drawn["position"])
        for step in range(3):
            if step:
                fixed.predict(Move({"position": 0.5}))
                plain.predict(Move({"position": 0.5}))
            fixed.update(z)
            plain.update(z)
            np.testing.assert_array_equal(fixed.belief.log_weights, plain.belief.log_weights)
            np.testing.assert_array_equal(
                fixed.belief.states["position"], plain.belief.states["position"]
            )


def test_the_reference_resampler_gives_the_same_episode():
    fast, ref = (
        ParticleFilter(LINE, identity(), Translation("position"), 300, reference=r)
        for r in (False, True)
    )
    for f in (fast, ref):
        f.reset(np.random.default_rng(3))
        f.update([1.0])
        for z in (2.1, 2.9, 4.2):
            f.predict(Move({"position": 1.0}))
            f.update([z])
    np.testing.assert_array_equal(fast.belief.states["position"], ref.belief.states["position"])
    np.testing.assert_array_equal(fast.belief.log_weights, ref.belief.log_weights)
