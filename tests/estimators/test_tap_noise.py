"""A Gaussian model whose noise each observation reads from its own auxiliary values."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from activetouch.beliefs import GridAxis
from activetouch.estimators.gaussian_mean import FunctionGaussianLikelihood
from activetouch.estimators.grid_marginal import MarginalGridLikelihood
from activetouch.estimators.tap_noise import BinnedNoise, TapNoiseLikelihood


def _mean():
    return FunctionGaussianLikelihood(
        lambda s: np.stack([s["x"], np.sin(np.radians(s["a"]))], 1), np.array([0.04, 0.01])
    )


def test_binned_noise_recovers_each_bins_variance():
    rng = np.random.default_rng(0)
    aux = rng.uniform(0, 1, (20000, 2))
    sd = np.where(aux[:, :1] < 0.5, 1.0, 3.0) * np.array([[1.0, 0.1]])  # by the first value only
    noise = BinnedNoise.fit(aux, rng.normal(0, 1, (20000, 2)) * sd, by=[0], bins=[2], prior=0)
    got = noise(np.array([[0.1, 0.9], [0.9, 0.1]]))
    np.testing.assert_allclose(got, [[1.0, 0.01], [9.0, 0.09]], rtol=0.06)
    # two values, quantile bins: every bin holds about the same number of training points
    two = BinnedNoise.fit(aux, np.ones((20000, 1)), by=[1, 0], bins=[3, 4])
    assert two.variance.shape == (3, 4, 1) and np.allclose(two.variance, 1.0)
    assert [e.size for e in two.edges] == [2, 3]


def test_binned_noise_shrinks_each_bin_towards_the_overall_variance():
    obs = np.array([[0.0], [0.1], [0.2], [1.0]])  # two bins of two, split at 0.15
    res = np.array([[1.0], [1.0], [1.0], [3.0]])
    noise = BinnedNoise.fit(obs, res, by=[0], bins=[2], prior=3.0)
    overall = np.mean(res**2)  # 3
    assert noise(np.array([[0.05]]))[0, 0] == pytest.approx((2.0 + 3 * overall) / 5)
    assert noise(np.array([[0.5]]))[0, 0] == pytest.approx((10.0 + 3 * overall) / 5)
    # no bins: one variance for all
    flat = BinnedNoise((), (), [2.0, 3.0])
    np.testing.assert_array_equal(flat(np.zeros((3, 5))), [[2.0, 3.0]] * 3)


def test_bad_noise_inputs():
    with pytest.raises(ValueError, match="one edge array per value"):
        BinnedNoise([0, 1], [[0.5]], np.ones((2, 1)))
    with pytest.raises(ValueError, match="finite and > 0"):
        BinnedNoise([0], [[0.5]], [[1.0], [0.0]])
    with pytest.raises(ValueError, match="one bin count"):
        BinnedNoise.fit(np.zeros((3, 1)), np.zeros((3, 1)), by=[0], bins=[0])
    with pytest.raises(ValueError, match=r"\(n, V\) observations"):
        BinnedNoise.fit(np.zeros((3, 1)), np.zeros((2, 1)), by=[0], bins=[1])
    with pytest.raises(ValueError, match="predicts the first 2"):
        TapNoiseLikelihood(_mean(), BinnedNoise((), (), [1.0, 1.0]), dims=2).observation_noise(
            [0.0]
        )


@settings(max_examples=25, deadline=None)
@given(
    z=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    x=st.lists(st.floats(-3, 3), min_size=1, max_size=4),
)
def test_log_likelihood_is_the_gaussian_with_the_observations_own_variance(z, x):
    # the third value is auxiliary: its bin sets the variance of the two modelled values
    noise = BinnedNoise([2], [[0.0]], [[0.5, 0.2], [2.0, 0.8]])
    m = TapNoiseLikelihood(_mean(), noise, dims=2)
    states = {"x": np.array(x), "a": np.full(len(x), 30.0)}
    sd = np.sqrt([0.5, 0.2] if z[2] < 0.0 else [2.0, 0.8])
    want = norm.logpdf(z[0], states["x"], sd[0]) + norm.logpdf(z[1], np.sin(np.radians(30)), sd[1])
    np.testing.assert_allclose(m.log_likelihood(z, states), want, rtol=1e-10, atol=1e-10)


def test_grid_cells_use_each_observations_own_variance():
    noise = BinnedNoise([2], [[0.0]], [[0.04, 0.01], [0.36, 0.09]])
    m = TapNoiseLikelihood(_mean(), noise, dims=2)
    axes = [GridAxis("x", [0.0, 1.0, 2.0]), GridAxis("a", [5.0, 15.0])]
    offsets = {"a": [-4.0, 0.0, 4.0]}
    grid = MarginalGridLikelihood(m, axes, offsets)
    for aux, sd in ((-1.0, (0.2, 0.1)), (1.0, (0.6, 0.3))):
        z = np.array([1.1, 0.2, aux])
        got = grid.log_likelihood(z)
        for i, x in enumerate([0.0, 1.0, 2.0]):
            for j, a in enumerate([5.0, 15.0]):
                dens = [
                    norm.pdf(z[0], x, sd[0]) * norm.pdf(z[1], np.sin(np.radians(a + da)), sd[1])
                    for da in offsets["a"]
                ]
                assert np.isclose(got[i * 2 + j], np.log(np.mean(dens)))
    # a plain model: the grid uses its fixed noise, as before
    plain = MarginalGridLikelihood(_mean(), axes, offsets)
    flat = MarginalGridLikelihood(TapNoiseLikelihood(_mean(), BinnedNoise((), (), [0.04, 0.01]), 2),
                                  axes, offsets)  # fmt: skip
    np.testing.assert_allclose(
        flat.log_likelihood([1.1, 0.2, 5.0]), plain.log_likelihood([1.1, 0.2])
    )
