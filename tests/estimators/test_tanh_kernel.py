"""The compiled tanh kernel gives np.tanh's bits (activetouch.estimators.kernels.tanh)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from activetouch.estimators.kernels import tanh as kernel

try:
    from numpy._core._multiarray_umath import __cpu_features__ as CPU
except ImportError:  # NumPy 1.x
    from numpy.core._multiarray_umath import __cpu_features__ as CPU


def same_bits(a, b) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.skipif(
    not (CPU.get("AVX2") and CPU.get("FMA3")), reason="NumPy's SVML tanh needs AVX2 and FMA3"
)
def test_numpys_table_is_found_and_verified_where_numpy_uses_its_svml_tanh():
    # a silent fallback to np.tanh would keep the bits but lose the speed
    table = kernel.compiled_table()
    assert table is not None and table.shape == (16 * 18,)


def test_equals_np_tanh_bit_for_bit_on_four_million_values_and_the_specials():
    rng = np.random.default_rng(0)
    # magnitudes up to the largest double (exp overflows to inf at the top), and an infinite
    # bias (inf - inf is NaN): both are inputs the kernel must treat as np.tanh does
    with np.errstate(over="ignore", invalid="ignore"):
        h = np.concatenate(
            [
                rng.normal(0.0, 3.0, (20000, 50)),
                rng.uniform(-25.0, 25.0, (20000, 50)),
                np.exp(rng.uniform(-745.0, 710.0, (20000, 50)))
                * rng.choice([-1.0, 1.0], (20000, 50)),
                np.tile(kernel.probe_inputs()[0, :50], (20000, 1)),
            ]
        )
        bias = rng.normal(0.0, 1.0, 50)
        bias[:3] = (-0.0, 0.0, np.inf)
        expected = np.tanh(h + bias)
    kernel.add_tanh(h, bias)
    assert same_bits(h, expected)


@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(1, 5), st.integers(1, 9)), elements=st.floats()),
    st.floats(),
)
def test_equals_np_tanh_for_any_float(h, b):
    bias = np.full(h.shape[1], b)
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf; the largest floats' sum
        expected = np.tanh(h + bias)
    kernel.add_tanh(h, bias)
    assert same_bits(h, expected)


def test_a_non_contiguous_block_takes_numpys_path_with_the_same_result():
    h = np.random.default_rng(1).normal(0.0, 2.0, (40, 30))[:, ::3]
    expected = np.tanh(h + 0.5)
    kernel.add_tanh(h, np.full(10, 0.5))
    assert same_bits(h, expected)
