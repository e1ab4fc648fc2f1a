"""Fixtures of the data set tests: the real edge taps, and a simulated set in their format."""

import pytest
from bristol_sets import REAL_EDGE, simulated_edge_set


@pytest.fixture(scope="module")  # module-scoped tasks are built on it
def real_edge():
    if not REAL_EDGE.is_dir():
        pytest.skip(
            f"the real TacTip edge taps are not at {REAL_EDGE} "
            "(../shared from the project root, or set ACTIVETOUCH_SHARED)"
        )
    return REAL_EDGE


@pytest.fixture(scope="session")
def sim_edge(tmp_path_factory):
    """A simulated 400-tap edge data set of another TacTip, written once per session."""
    return simulated_edge_set(tmp_path_factory.mktemp("sim-edge"), 400, seed=0)
