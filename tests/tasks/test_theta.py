"""check_thetas: one vector (the per-episode path in plain Python) and many, the same answers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from activetouch.tasks.theta import check_thetas

BOUNDS = (np.array([0.01, -40.0]), np.array([0.999, 0.0]))
NAMES = ("threshold", "focal point")

edge = st.sampled_from([0.01, 0.999, -40.0, 0.0, -0.0, 0.01 - 5e-10, 0.999 + 5e-10, 1e-9, -1e-9])
value = st.one_of(st.floats(-50.0, 2.0), edge)


@settings(max_examples=300, deadline=None)
@given(a=value, b=value)
def test_one_vector_is_checked_and_clipped_as_a_batch_of_one(a, b):
    one = np.array([a, b])
    try:
        fast = check_thetas(one, BOUNDS, NAMES)
    except ValueError as error:
        with pytest.raises(ValueError, match=str(error).split(" is ")[0].replace("[", r"\[")):
            check_thetas([[a, b]], BOUNDS, NAMES)
        return
    batch = check_thetas([[a, b]], BOUNDS, NAMES)
    assert fast.shape == batch.shape == (1, 2)
    assert fast.tobytes() == batch.tobytes()  # the same bits, signed zeros included


def test_one_vector_errors_name_the_problem():
    with pytest.raises(ValueError, match="finite"):
        check_thetas(np.array([np.nan, -20.0]), BOUNDS, NAMES)
    with pytest.raises(ValueError, match="outside the bounds"):
        check_thetas(np.array([0.5, 1.0]), BOUNDS, NAMES)
    assert check_thetas(np.array([0.999 + 5e-10, -20.0]), BOUNDS, NAMES)[0, 0] == 0.999
