import types

import numpy as np
import pytest
from filterpy.monte_carlo import systematic_resample
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from activetouch.estimators import resample
from activetouch.estimators.resampling import METHODS, filterpy_resample

weights = arrays(float, st.integers(1, 60), elements=st.floats(0, 1)).filter(
    lambda w: w.sum() > 1e-6
)


@settings(max_examples=80, deadline=None)  # the first call loads the compiled merge
@given(weights, st.integers(0, 2**32 - 1))
def test_systematic_copies_each_particle_floor_or_ceil_of_n_w_times(w, seed):
    idx = resample(w, np.random.default_rng(seed))
    n = w.size
    counts = np.bincount(idx, minlength=n)
    expected = n * w / w.sum()
    assert idx.size == n and np.all(np.diff(idx) >= 0)
    assert np.all(counts >= np.floor(expected - 1e-9))
    assert np.all(counts <= np.ceil(expected + 1e-9))
    assert np.all(counts[w == 0] == 0)


@settings(max_examples=30, deadline=None)
@given(weights, st.sampled_from(METHODS), st.integers(0, 2**32 - 1))
def test_every_method_returns_valid_indices_of_possible_particles(w, method, seed):
    idx = resample(w, np.random.default_rng(seed), method)
    assert idx.shape == w.shape and idx.dtype == np.intp
    assert np.all(w[idx] > 0)


@pytest.mark.parametrize("method", METHODS)
def test_resampling_is_unbiased(method):
    # E[count_i] = n w_i, so the resampled particle set keeps the weighted mean in expectation.
    w = np.array([0.05, 0.3, 0.0, 0.15, 0.5])
    x = np.array([-3.0, 1.0, 100.0, 2.0, 4.0])
    rng = np.random.default_rng(0)
    draws = 4000
    counts = np.zeros(w.size)
    means = np.empty(draws)
    for i in range(draws):
        idx = resample(w, rng, method)
        counts += np.bincount(idx, minlength=w.size)
        means[i] = x[idx].mean()
    counts /= draws
    # a count is at most Binomial(5, w_i): sd of its mean over the draws < sqrt(5 / 4 / draws)
    np.testing.assert_allclose(counts, 5 * w, atol=5 * np.sqrt(1.25 / draws))
    sd = np.sqrt(np.dot(w, (x - np.dot(w, x)) ** 2) / 5 / draws)  # multinomial bound
    assert abs(means.mean() - np.dot(w, x)) < 5 * sd


def test_same_generator_state_same_indices_and_no_global_state_touched():
    w = np.random.default_rng(1).random(50)
    # filterpy draws from numpy's legacy global state; ours must leave it alone
    before = np.random.get_state()  # noqa: NPY002
    a = resample(w, np.random.default_rng(7))
    b = resample(w, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    after = np.random.get_state()  # noqa: NPY002
    assert before[2:] == after[2:] and np.array_equal(before[1], after[1])


class _Offset:
    """A stand-in generator whose uniform draw is the largest float below 1."""

    def random(self, size=None):
        top = np.nextafter(1.0, 0.0)
        return top if size is None else np.full(size, top)


def test_round_off_in_the_cumulative_sum_is_guarded():
    w = np.full(10, 0.1)
    assert np.cumsum(w)[-1] < 1.0  # 0.9999999999999999
    # filterpy's own loop, fed the same offset, runs off the end of the cumulative sum
    raw = types.FunctionType(
        systematic_resample.__code__,
        {**systematic_resample.__globals__, "random": _Offset().random},
    )
    with pytest.raises(IndexError):
        raw(w)
    idx = resample(w, _Offset())
    # positions that fall on a cell boundary may go either way; none may fall off the end
    assert idx.size == 10 and idx[-1] == 9
    assert np.all(np.abs(np.bincount(idx, minlength=10) - 1) <= 1)


def test_invalid_weights_and_methods_raise():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="all zero"):
        resample([0.0, 0.0], rng)
    with pytest.raises(ValueError, match="finite and >= 0"):
        resample([0.5, -0.1], rng)
    with pytest.raises(ValueError, match="finite and >= 0"):
        resample([0.5, np.nan], rng)
    with pytest.raises(ValueError, match="non-empty 1-D"):
        resample([], rng)
    with pytest.raises(ValueError, match="unknown resampling method 'residual'"):
        resample([1.0], rng, "residual")


@settings(max_examples=60, deadline=None)
@given(weights, st.sampled_from(METHODS), st.integers(0, 2**32 - 1))
def test_the_vectorised_schemes_give_filterpys_indices_from_the_same_numbers(w, method, seed):
    a = resample(w, np.random.default_rng(seed), method)
    b = filterpy_resample(w, np.random.default_rng(seed), method)
    np.testing.assert_array_equal(a, b)


def test_the_vectorised_schemes_match_filterpy_on_a_large_peaked_set():
    rng = np.random.default_rng(3)
    w = np.exp(-0.5 * rng.normal(0, 30, 20000) ** 2)  # most weights underflow to 0
    for method in METHODS:
        a = resample(w, np.random.default_rng(4), method)
        np.testing.assert_array_equal(a, filterpy_resample(w, np.random.default_rng(4), method))


@settings(max_examples=100, deadline=None)
@given(weights, st.booleans(), st.integers(0, 2**32 - 1))
def test_the_merge_finds_np_searchsorteds_indices(w, stratified, seed):
    from activetouch.estimators.kernels.resampling import sorted_search

    rng = np.random.default_rng(seed)
    cumulative = np.cumsum(w / w.sum())
    offsets = rng.random(w.size) if stratified else np.array([rng.random()])
    positions = (offsets + np.arange(w.size)) / w.size
    expected = np.searchsorted(cumulative, positions, side="right")
    assert np.array_equal(sorted_search(cumulative, offsets), expected)
