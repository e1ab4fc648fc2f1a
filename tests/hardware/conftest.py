"""Shared fixtures of the hardware tests."""

import pytest

from activetouch.hardware import WorkspaceLimits
from activetouch.hardware.sim import SimulatedAbbController


@pytest.fixture
def limits():
    return WorkspaceLimits([-100, -100, -20], [100, 100, 100], 50.0, 60.0)


@pytest.fixture
def controller():
    with SimulatedAbbController(time_scale=0) as sim:
        yield sim
