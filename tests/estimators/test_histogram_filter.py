import numpy as np
import pytest

from activetouch.actions import Move
from activetouch.beliefs import GridAxis
from activetouch.estimators import (
    GaussianLikelihood,
    HistogramFilter,
    HistogramLikelihood,
    StateEstimator,
    Translation,
)


def make_filter():
    axes = [GridAxis("position", [0.0, 1.0, 2.0]), GridAxis("object", [0.0, 1.0])]
    mu = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [5.0]])  # cells in (position, object) order
    return HistogramFilter(axes, GaussianLikelihood.from_moments(mu, 1.0)), mu


def test_posterior_equals_hand_computed_bayes_with_shift():
    f, mu = make_filter()
    assert isinstance(f, StateEstimator)
    post = np.full(6, 1 / 6)
    obs_seq = [2.2, 3.9, 0.5]
    for i, z in enumerate(obs_seq):
        f.update(np.array([z]))
        lik = np.exp(-0.5 * (z - mu[:, 0]) ** 2)
        post = post * lik / np.sum(post * lik)
        np.testing.assert_allclose(f.belief.prob.ravel(), post, atol=1e-12)
        if i == 0:
            f.predict(Move({"position": 1.0}))
            g = post.reshape(3, 2)
            shifted = np.vstack([np.full((1, 2), 1 / 6), g[:2]])
            post = (shifted / shifted.sum()).ravel()
            np.testing.assert_allclose(f.belief.prob.ravel(), post, atol=1e-12)
    s = f.summary()
    assert s.step == 3
    k = np.argmax(post.reshape(3, 2).sum(axis=0))
    assert s.estimate["object"] == float(k)
    assert s.probability["object"] == pytest.approx(post.reshape(3, 2).sum(axis=0)[k], abs=1e-12)


def test_reset_restores_prior():
    f, _ = make_filter()
    f.update(np.array([4.0]))
    f.reset(np.random.default_rng(0))
    np.testing.assert_allclose(f.belief.prob, 1 / 6)
    assert f.summary().step == 0


def test_move_on_other_axis_is_ignored_by_position_translation():
    f, _ = make_filter()
    f.update(np.array([4.0]))
    before = f.belief.prob.copy()
    f.predict(Move({"angle": 30.0}))
    np.testing.assert_array_equal(f.belief.prob, before)


def test_with_histogram_likelihood():
    rng = np.random.default_rng(0)
    axes = [GridAxis("position", np.arange(4.0)), GridAxis("object", [0.0, 1.0])]
    centres = np.arange(8.0)
    idx = np.repeat(np.arange(8), 30)
    taps = centres[idx, None] + rng.normal(0, 0.2, (idx.size, 1))
    f = HistogramFilter(axes, HistogramLikelihood(bins=16).fit(taps, idx))
    f.update(np.array([5.0]))  # cell 5 = position 2, object 1
    assert f.belief.map() == {"position": 2.0, "object": 1.0}


def test_mismatched_model_and_grid():
    axes = [GridAxis("position", [0.0, 1.0, 2.0])]
    with pytest.raises(ValueError, match="2 states but the grid"):
        HistogramFilter(axes, GaussianLikelihood.from_moments(np.zeros((2, 1)), 1.0))


def test_nan_observation_is_rejected():
    f, _ = make_filter()
    with pytest.raises(ValueError, match="NaN"):
        f.update(np.array([np.nan]))


def test_translation_noise_on_states():
    m = Translation("position", noise_scale=0.01, noise_offset=1.0)
    rng = np.random.default_rng(0)
    out = m.move(
        {"position": np.zeros(200000), "object": np.ones(200000)}, Move({"position": 4.0}), rng
    )
    assert out["position"].mean() == pytest.approx(4.0, abs=1e-3)
    assert out["position"].std() == pytest.approx(0.05, rel=0.01)
    np.testing.assert_array_equal(out["object"], 1.0)
    with pytest.raises(ValueError, match="no variable 'angle'"):
        Translation("angle").move({"position": np.zeros(2)}, Move({"angle": 1.0}), rng)
    with pytest.raises(ValueError, match=">= 0"):
        Translation("x", noise_scale=-1)
