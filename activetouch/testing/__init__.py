"""Conformance checkers for every role, for users' components as much as for ours.

Modelled on Gymnasium's ``check_env`` and scikit-learn's ``check_estimator``:
each function runs a component through its role's documented contract and
raises :class:`ConformanceError` naming the rule it breaks.

- :func:`check_state_estimator`, :func:`check_observation_model`, :func:`check_motion_model`
- :func:`check_decision_maker`, :func:`check_policy_family`
- :func:`check_world`, :func:`check_task`, :func:`check_optimiser`
"""

from activetouch.testing.checks import (
    ConformanceError,
    check_decision_maker,
    check_motion_model,
    check_observation_model,
    check_optimiser,
    check_policy_family,
    check_state_estimator,
    check_task,
    check_world,
)

__all__ = [
    "ConformanceError",
    "check_decision_maker",
    "check_motion_model",
    "check_observation_model",
    "check_optimiser",
    "check_policy_family",
    "check_state_estimator",
    "check_task",
    "check_world",
]
