"""The agent registry: tasks accept registered estimator names, and refuse others by name."""

import numpy as np
import pytest

from activetouch.estimators import HistogramFilter
from activetouch.tasks.agents import (
    HistogramAgent,
    agent_names,
    make_agent,
    register_agent,
    unregister_agent,
)
from activetouch.tasks.perception import CurvatureTask


class ShiftedHistogram(HistogramAgent):
    """A user's agent: the histogram filter under another name (keeps the fast path)."""


@pytest.fixture
def registered():
    register_agent("shifted histogram", ShiftedHistogram)
    yield "shifted histogram"
    unregister_agent("shifted histogram")


def test_builtin_names_in_order():
    assert agent_names()[:3] == ("histogram", "particle", "kalman")


def test_a_registered_name_reaches_the_task(registered):
    task = CurvatureTask(estimator=registered)
    assert isinstance(task.agent, ShiftedHistogram)
    assert isinstance(task.estimator(), HistogramFilter)
    assert task.vectorised  # it declares the fast path, so the engine runs it
    rng = np.random.default_rng(0)
    same = CurvatureTask().returns([[0.5, -20.0]] * 50, np.random.default_rng(0))
    assert np.array_equal(task.returns([[0.5, -20.0]] * 50, rng), same)


def test_taken_and_unknown_names_are_refused(registered):
    with pytest.raises(ValueError, match="already registered"):
        register_agent(registered, HistogramAgent)
    register_agent(registered, HistogramAgent, replace=True)
    with pytest.raises(ValueError, match=r"estimator must be one of .*'shifted histogram'"):
        CurvatureTask(estimator="grid")


def test_defaults_come_before_the_registry():
    own = HistogramAgent()
    assert make_agent("particle", {"particle": own}) is own
    assert make_agent(own) is own
