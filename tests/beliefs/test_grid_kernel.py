"""The compiled two-axis grid belief against its NumPy path: the same bits."""

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from activetouch.beliefs import GridAxis, GridBelief
from activetouch.beliefs.kernels import grid_kernel


def _pair(shape, log_prob=None):
    """A belief on the compiled path and the same belief on NumPy's."""
    axes = [
        GridAxis("position", np.arange(shape[0]) * 0.5),
        GridAxis("object", np.arange(shape[1])),
    ]
    compiled = GridBelief(axes, log_prob)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(GridBelief, "compiled", False)
        reference = GridBelief(axes, log_prob)
    return compiled, reference


def _same(a, b):
    assert np.array_equal(a.log_prob, b.log_prob)
    sa, sb = a.summary(3), b.summary(3)
    assert sa.estimate == sb.estimate and sa.probability == sb.probability


def test_the_kernel_is_used_for_two_axes_only():
    assert grid_kernel((100, 5)) is not None  # this machine's NumPy calls the C library's exp
    assert grid_kernel((5, 100)) is not None
    for shape in [(100,), (1, 5), (5, 1), (4, 3, 2)]:
        assert grid_kernel(shape) is None
    compiled, reference = _pair((100, 5))
    assert compiled._kernel is not None and reference._kernel is None
    assert compiled.copy()._kernel is compiled._kernel


@settings(max_examples=60, deadline=None)
@given(
    n0=st.integers(2, 70),
    n1=st.integers(2, 40),
    seed=st.integers(0, 2**32 - 1),
    cells=st.integers(-80, 80),
)
def test_update_shift_and_summary_are_numpys_bit_for_bit(n0, n1, seed, cells):
    rng = np.random.default_rng(seed)
    prior = rng.normal(0.0, 4.0, (n0, n1))
    prior.reshape(-1)[rng.random(n0 * n1) < 0.2] = -np.inf
    prior.reshape(-1)[rng.integers(n0 * n1)] = 0.0  # at least one possible cell
    compiled, reference = _pair((n0, n1), prior)
    _same(compiled, reference)
    for _ in range(3):
        ll = rng.normal(0.0, 30.0, (n0, n1))
        ll.reshape(-1)[rng.random(n0 * n1) < 0.1] = -np.inf
        ll.reshape(-1)[rng.integers(n0 * n1)] = 0.0
        ll[np.isneginf(compiled.log_prob)] = 0.0  # keep some mass possible
        for b in (compiled, reference):
            b.update(ll)
        _same(compiled, reference)
        for b in (compiled, reference):
            b.shift("position", 0.5 * cells)
        _same(compiled, reference)
    flat = rng.normal(0.0, 1.0, n0 * n1)  # a flat likelihood, and a non-contiguous one
    for b in (compiled, reference):
        b.update(flat)
        b.update(np.asfortranarray(flat.reshape(n0, n1)))
    _same(compiled, reference)


def test_bad_likelihoods_fail_as_on_numpys_path():
    for bad, message in [(np.nan, "NaN"), (np.inf, r"\+inf")]:
        ll = np.zeros((10, 4))
        ll[3, 2] = bad
        for b in _pair((10, 4)):
            with pytest.raises(ValueError, match=message):
                b.update(ll)
            assert np.allclose(np.exp(b.log_prob).sum(), 1.0)  # unchanged
    for b in _pair((10, 4)):
        with pytest.raises(ValueError, match="zero likelihood"):
            b.update(np.full((10, 4), -np.inf))


def test_a_pickled_belief_checks_its_kernel_where_it_is_unpickled():
    compiled, _ = _pair((30, 4))
    compiled.update(np.random.default_rng(0).normal(size=(30, 4)))
    copy = pickle.loads(pickle.dumps(compiled))
    assert copy._kernel is grid_kernel((30, 4))  # made (and checked) by grid_kernel here
    _same(copy, compiled)
