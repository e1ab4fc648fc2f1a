import numpy as np
import pytest
from filterpy.kalman import KalmanFilter as FilterpyKalman
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr
from scipy.stats import multivariate_normal

from activetouch.actions import Move
from activetouch.beliefs import ContinuousVariable, DiscreteVariable, GaussianBelief, StateSpace
from activetouch.estimators import (
    AngleRandomWalk,
    CompositeMotion,
    FunctionGaussianLikelihood,
    GaussianLikelihood,
    KalmanFilter,
    MotionModel,
    StateEstimator,
    Translation,
)
from activetouch.policies import ActiveFocal
from activetouch.tasks import ToyWorld, run_episode

POSITION = ContinuousVariable("position", -40.0, 0.0, resolution=0.4)
H = np.array([[1.0], [-0.5]])  # two readings, linear in the position
R = np.array([0.3, 0.8])
OFFSETS = {1.0: np.array([0.0, 1.0]), 2.0: np.array([0.5, -1.0])}


def linear(states):
    x = np.asarray(states["position"])[:, None]
    offset = np.stack([OFFSETS[float(o)] for o in np.atleast_1d(states.get("object", [1.0]))])
    return x @ H.T + offset


MOTION = Translation("position", noise_scale=0.1, noise_offset=1.0)


def scenario(seed=0, steps=8):
    rng = np.random.default_rng(seed)
    moves = rng.uniform(-5, 5, steps)
    zs = [rng.normal(size=2) + np.array([-20.0, 11.0]) for _ in range(steps)]
    return moves, zs


def test_single_hypothesis_equals_the_closed_form_and_filterpy():
    space = StateSpace([POSITION])
    f = KalmanFilter(space, FunctionGaussianLikelihood(linear, R), MOTION)
    assert isinstance(f, StateEstimator)
    m, p = -20.0, 40.0**2 / 12
    ref = FilterpyKalman(dim_x=1, dim_z=2)
    ref.x, ref.P, ref.F, ref.H, ref.R = np.array([[m]]), np.array([[p]]), np.eye(1), H, np.diag(R)
    ref.B = np.eye(1)
    moves, zs = scenario()
    for t, (u, z) in enumerate(zip(moves, zs, strict=True)):
        if t:
            q = (0.1 * (abs(u) + 1.0)) ** 2
            f.predict(Move({"position": u}))
            m, p = m + u, p + q
            ref.Q = q * np.eye(1)
            ref.predict(u=u)
        f.update(z)
        # information form of the scalar update: 1/p' = 1/p + sum h^2/r
        innovation = z - (H[:, 0] * m + OFFSETS[1.0])
        p_new = 1.0 / (1.0 / p + np.sum(H[:, 0] ** 2 / R))
        m = m + p_new * np.sum(H[:, 0] * innovation / R)
        p = p_new
        ref.update(z - OFFSETS[1.0])
        b = f.belief
        assert isinstance(b, GaussianBelief)
        assert b.means[0, 0] == pytest.approx(m, abs=1e-9)
        assert b.covariances[0, 0, 0] == pytest.approx(p, rel=1e-9)
        assert ref.x[0, 0] == pytest.approx(m, abs=1e-9)
    s = f.summary()
    assert s.step == len(zs)
    assert s.estimate["position"] == pytest.approx(m, abs=1e-9)
    assert s.probability["position"] == pytest.approx(2 * ndtr(0.2 / np.sqrt(p)) - 1, abs=1e-9)


def test_a_bank_weights_hypotheses_by_their_innovation_likelihoods():
    space = StateSpace([DiscreteVariable("object", [1, 2]), POSITION])
    f = KalmanFilter(space, FunctionGaussianLikelihood(linear, R), MOTION)
    moves, zs = scenario(seed=1)
    log_w = np.log([0.5, 0.5])
    state = {1.0: (-20.0, 40.0**2 / 12), 2.0: (-20.0, 40.0**2 / 12)}
    for t, (u, z) in enumerate(zip(moves, zs, strict=True)):
        if t:
            f.predict(Move({"position": u}))
        f.update(z)
        for k, obj in enumerate((1.0, 2.0)):
            m, p = state[obj]
            if t:
                m, p = m + u, p + (0.1 * (abs(u) + 1.0)) ** 2
            predicted = H[:, 0] * m + OFFSETS[obj]
            s = p * np.outer(H[:, 0], H[:, 0]) + np.diag(R)
            log_w[k] += multivariate_normal(predicted, s).logpdf(z)
            gain = p * H[:, 0] @ np.linalg.inv(s)
            state[obj] = (m + gain @ (z - predicted), p - gain @ H[:, 0] * p)
        expected = np.exp(log_w - np.logaddexp.reduce(log_w))
        np.testing.assert_allclose(f.belief.weights, expected, rtol=1e-9, atol=1e-300)
        np.testing.assert_allclose(
            f.belief.means[:, 0], [state[1.0][0], state[2.0][0]], rtol=0, atol=1e-9
        )
    s = f.summary()
    assert s.probability["object"] == pytest.approx(expected.max(), rel=1e-9)
    f.reset(np.random.default_rng(0))
    np.testing.assert_allclose(f.belief.weights, 0.5)
    assert f.summary().step == 0 and f.belief.means[0, 0] == -20.0


def test_periodic_angle_wraps_through_predict_and_update():
    angle = ContinuousVariable("angle", 0.0, 360.0, resolution=10.0, periodic=True)
    space = StateSpace([angle, ContinuousVariable("position", 0.0, 20.0, 0.5)])
    model = FunctionGaussianLikelihood(
        lambda s: np.stack(
            [np.cos(np.radians(s["angle"])), np.sin(np.radians(s["angle"])), s["position"]], 1
        ),
        [1e-4, 1e-4, 0.25],
    )
    b3 = CompositeMotion(Translation("position", 0.01, 1.0), AngleRandomWalk())
    with pytest.raises(ValueError, match="needs a prior_variance or segments >= 2"):
        KalmanFilter(space, model, b3)
    f = KalmanFilter(space, model, b3, {"angle": 355.0}, {"angle": 25.0})
    f.predict(Move({"position": 2.0}))
    assert f.belief.covariances[0, 0, 0] == pytest.approx(25.0 + (0.5 * 3) ** 2)
    truth = np.radians(3.0)
    f.update([np.cos(truth), np.sin(truth), 12.0])
    estimate = f.summary().estimate["angle"]
    assert 0.0 <= estimate < 360.0
    # a reading worth 0.6 degrees (sd) against a prior of 5.2 degrees: close to the reading
    assert abs(angle.difference(estimate, 3.0)) < 0.5


class Teleport(MotionModel):
    def move(self, states, action, rng):
        return dict(states)


def test_errors():
    space = StateSpace([POSITION])
    model = FunctionGaussianLikelihood(linear, R)
    discrete = GaussianLikelihood.from_moments(np.zeros((2, 1)), np.ones((2, 1)))
    with pytest.raises(TypeError, match="GaussianMeanLikelihood"):
        KalmanFilter(space, discrete, MOTION)
    with pytest.raises(ValueError, match="at least one continuous"):
        KalmanFilter(StateSpace([DiscreteVariable("object", [1, 2])]), model, MOTION)
    with pytest.raises(ValueError, match=r"prior_mean names \['angle'\]"):
        KalmanFilter(space, model, MOTION, prior_mean={"angle": 1.0})
    with pytest.raises(ValueError, match="prior variances must be > 0"):
        KalmanFilter(space, model, MOTION, prior_variance={"position": 0.0})
    with pytest.raises(ValueError, match="cannot also be split into segments"):
        KalmanFilter(space, model, MOTION, prior_mean={"position": -3.0}, segments=2)
    with pytest.raises(ValueError, match="segments for 'position' must be >= 1"):
        KalmanFilter(space, model, MOTION, segments=0)
    with pytest.raises(ValueError, match=r"segments names \['angle'\]"):
        KalmanFilter(space, model, MOTION, segments={"angle": 2})
    f = KalmanFilter(space, model, Translation("angle"))
    with pytest.raises(ValueError, match=r"moves \['angle'\]"):
        f.predict(Move({"angle": 1.0}))
    f = KalmanFilter(space, model, Teleport())
    with pytest.raises(NotImplementedError, match="not an additive Gaussian"):
        f.predict(Move({"position": 1.0}))
    with pytest.raises(ValueError, match="observation has 3 values; the filter expects 2"):
        f.update([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="NaN or infinite"):
        f.update([1.0, np.nan])


def test_segments_split_the_uniform_prior_into_equal_gaussians():
    space = StateSpace([DiscreteVariable("object", [1, 2]), POSITION])
    f = KalmanFilter(space, FunctionGaussianLikelihood(linear, R), MOTION, segments=4)
    b = f.belief
    assert len(b) == 8
    np.testing.assert_array_equal(b.hypotheses["object"], [1, 1, 1, 1, 2, 2, 2, 2])
    np.testing.assert_allclose(b.means[:4, 0], [-35.0, -25.0, -15.0, -5.0])
    np.testing.assert_allclose(b.covariances[:, 0, 0], 100 / 12)
    np.testing.assert_allclose(b.marginal("object"), [0.5, 0.5])
    # the mixture's moments are the uniform prior's
    assert b.mean()["position"] == pytest.approx(-20.0)
    assert b.covariance()[0, 0] == pytest.approx(40**2 / 12)


def test_runs_the_toy_loop_with_a_filter_bank():
    world = ToyWorld()
    space = StateSpace(
        [ContinuousVariable("position", -20.0, 20.0, 1.0), DiscreteVariable("object", [0, 1, 2])]
    )
    model = FunctionGaussianLikelihood(
        lambda s: world.mean(s["position"], s["object"]), world.noise**2
    )
    f = KalmanFilter(space, model, Translation("position", 0.1, 2.0), segments=4)
    assert len(f.belief) == 3 * 4
    rng = np.random.default_rng(0)
    runs = [run_episode(world, f, ActiveFocal(0.95, 0.0), rng, max_steps=20) for _ in range(50)]
    accuracy = np.mean([e.correct for e in runs])
    # The bump's response is far from linear over a 10 mm segment, so the bank is an
    # approximation (92% over 100 episodes; one Gaussian per object manages 40%);
    # it must still beat guessing (1/3) by a wide margin.
    assert accuracy > 0.8


PINS = np.linspace(-40.0, 0.0, 127)


def bumps(states):
    """A TacTip-shaped nonlinear tap: 254 values, a bump per object under the sensor."""
    x = np.asarray(states["position"])[:, None]
    width = 2.0 + np.asarray(states.get("object", np.ones(x.shape[0])))[:, None]
    bump = np.exp(-((PINS - x) ** 2) / width**2)
    return np.concatenate([bump, 0.5 * bump * (PINS - x) / width], axis=1)


@pytest.mark.parametrize("noise", [1e-2, 1e-4])
def test_the_information_form_gives_filterpys_posterior(noise):
    """The bank's update and filterpy's UKF update, on a 254-value nonlinear tap, agree."""
    space = StateSpace([DiscreteVariable("object", [1, 2, 3]), POSITION])
    # Unequal noise: with 252 equal eigenvalues filterpy's logpdf (scipy.linalg.eigh,
    # LAPACK dsyevr in the bundled OpenBLAS) raises LinAlgError("Internal Error").
    model = FunctionGaussianLikelihood(bumps, noise * np.linspace(0.5, 1.5, 254))
    fast = KalmanFilter(space, model, MOTION, segments=5)
    ref = KalmanFilter(space, model, MOTION, segments=5, reference=True)
    assert len(ref.filters) == 15 and not fast.filters
    rng = np.random.default_rng(5)
    truth = {"object": np.array([2.0]), "position": np.array([-17.3])}
    for t in range(6):
        if t:
            u = rng.uniform(-3, 3)
            truth["position"] = truth["position"] + u
            for f in (fast, ref):
                f.predict(Move({"position": u}))
        z = bumps(truth)[0] + rng.normal(0, np.sqrt(noise), 254)
        for f in (fast, ref):
            f.update(z)
        a, b = fast.belief, ref.belief
        # means of ~40 mm: filterpy's gain comes through a 254 x 254 inverse whose last
        # digits depend on the BLAS threads (a 1.03e-9 gap seen once in the suite), so
        # the bound is relative at 1e-10 (0.004 um here) besides the absolute 1e-9
        np.testing.assert_allclose(a.means, b.means, rtol=1e-10, atol=1e-9)
        # filterpy's P - K S K' cancels: P+ is 1e-5 of P when the tap is sharp, and K
        # comes through the inverse of S (condition number ~1e4), so it keeps ~7 digits
        scale = np.abs(b.covariances).max(axis=(1, 2))[:, None, None]
        np.testing.assert_allclose(a.covariances / scale, b.covariances / scale, atol=1e-6)
        # log weights of unlikely hypotheses reach -1e5 and more: compare them relatively
        np.testing.assert_allclose(a.log_weights, b.log_weights, rtol=1e-8, atol=1e-6)
        np.testing.assert_allclose(a.weights, b.weights, rtol=1e-6, atol=1e-12)
    a, b = fast.summary(), ref.summary()
    assert a.estimate == pytest.approx(b.estimate, abs=1e-9)
    assert a.probability == pytest.approx(b.probability, abs=1e-9)


def test_the_information_form_wraps_a_periodic_bank_like_filterpy():
    angle = ContinuousVariable("angle", 0.0, 360.0, resolution=10.0, periodic=True)
    space = StateSpace([angle, ContinuousVariable("position", 0.0, 20.0, 0.5)])

    def edge(s):
        a = np.radians(s["angle"])[:, None]
        x = s["position"][:, None]
        return np.concatenate([np.cos(a + 0.1 * PINS), np.sin(a) * np.tanh(x - 10 - PINS / 8)], 1)

    model = FunctionGaussianLikelihood(edge, 1e-2 * np.linspace(0.5, 1.5, 254))
    b3 = CompositeMotion(Translation("position", 0.01, 1.0), AngleRandomWalk())
    segments = {"angle": 6, "position": 2}
    fast, ref = (KalmanFilter(space, model, b3, segments=segments, reference=r) for r in (0, 1))
    rng = np.random.default_rng(2)
    for t in range(4):
        if t:
            for f in (fast, ref):
                f.predict(Move({"position": 1.5}))
        z = edge({"angle": np.array([358.0]), "position": np.array([7.0 + 1.5 * t])})[0]
        z = z + rng.normal(0, 0.1, 254)
        for f in (fast, ref):
            f.update(z)
        np.testing.assert_allclose(fast.belief.means, ref.belief.means, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            fast.belief.covariances, ref.belief.covariances, rtol=1e-7, atol=1e-12
        )
        np.testing.assert_allclose(fast.belief.log_weights, ref.belief.log_weights, atol=1e-6)
    assert np.all((fast.belief.means[:, 0] >= 0) & (fast.belief.means[:, 0] < 360))


@settings(max_examples=25, deadline=None)
@given(
    st.floats(-35.0, -5.0),
    st.floats(0.05, 20.0),
    st.floats(1e-4, 1.0),
    st.floats(0.3, 3.0),
    st.integers(0, 2**32 - 1),
)
def test_one_information_form_update_is_filterpys_update(mean, variance, noise, width, seed):
    """Any prior, noise and bump width: the same posterior and innovation likelihood."""
    pins = np.linspace(-40.0, 0.0, 40)

    def tap(states):
        x = np.asarray(states["position"])[:, None]
        return np.concatenate([np.exp(-((pins - x) ** 2) / width**2), np.tanh(pins - x)], 1)

    space = StateSpace([POSITION])
    r = noise * np.random.default_rng(seed).uniform(0.5, 1.5, 80)
    model = FunctionGaussianLikelihood(tap, r)
    prior = {"prior_mean": {"position": mean}, "prior_variance": {"position": variance}}
    fast = KalmanFilter(space, model, MOTION, **prior)
    ref = KalmanFilter(space, model, MOTION, **prior, reference=True)
    z = tap({"position": np.array([mean + 0.7])})[0]
    z = z + np.random.default_rng(seed).normal(0, np.sqrt(noise), 80)
    ll = fast._information_update(z)
    ref.filters[0].sigmas_f = ref._points.sigma_points(ref.filters[0].x, ref.filters[0].P)
    ref.filters[0].update(z)
    expected = ref.filters[0]
    assert fast._x[0, 0] == pytest.approx(expected.x[0], abs=1e-8 * (1 + abs(mean)))
    assert fast._P[0, 0, 0] == pytest.approx(expected.P[0, 0], rel=1e-6, abs=1e-12 * variance)
    assert ll[0] == pytest.approx(expected.log_likelihood, rel=1e-9, abs=1e-7)
