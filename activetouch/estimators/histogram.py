"""The histogram (grid) Bayesian filter: the BRL method of dissertation Table 3.2."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from activetouch.actions import Move
from activetouch.beliefs import AgentState, GridAxis, GridBelief
from activetouch.estimators.base import (
    MotionModel,
    ObservationModel,
    StateEstimator,
    check_generator,
)
from activetouch.estimators.translation import Translation


class HistogramFilter(StateEstimator):
    """Grid Bayesian filter with a deterministic-shift motion model.

    The belief is a :class:`~activetouch.beliefs.GridBelief` over the given
    axes; :meth:`predict` shifts it by the commanded move and :meth:`update`
    multiplies it by the observation model's likelihood of every grid cell
    (Table 3.1 with the attributes of Table 3.2).

    Parameters
    ----------
    axes : sequence of GridAxis
        The factored state space, e.g. position (mm) x object (class id).
    observation_model : ObservationModel
        A discrete model whose states are the grid cells in C (row-major)
        order, i.e. ``numpy.ravel_multi_index`` over the axes.
    motion_model : MotionModel, optional
        Defaults to a deterministic :class:`Translation` along the first axis.

    Examples
    --------
    >>> from activetouch.estimators import GaussianLikelihood
    >>> axes = [GridAxis("position", [0.0, 1.0]), GridAxis("object", [0, 1])]
    >>> model = GaussianLikelihood.from_moments(np.array([[0.], [1.], [2.], [3.]]), np.ones((4, 1)))
    >>> f = HistogramFilter(axes, model)
    >>> f.update(np.array([3.0]))
    >>> f.summary().estimate["object"]
    1.0
    """

    def __init__(
        self,
        axes: Sequence[GridAxis],
        observation_model: ObservationModel,
        motion_model: MotionModel | None = None,
    ) -> None:
        self.axes = tuple(axes)
        size = math.prod(len(a) for a in self.axes)
        if observation_model.n_states is None:
            raise ValueError("a histogram filter needs a discrete observation model")
        if observation_model.n_states != size:
            raise ValueError(
                f"observation model has {observation_model.n_states} states but the grid "
                f"{[len(a) for a in self.axes]} has {size} cells"
            )
        self.observation_model = observation_model
        self.motion_model = motion_model or Translation(self.axes[0].name)
        self._prior = GridBelief(self.axes)
        self._belief = self._prior.copy()
        self._steps = 0

    def reset(self, rng: np.random.Generator | None = None) -> None:
        check_generator(rng, type(self).__name__)
        self._belief = self._prior.copy()
        self._steps = 0

    def predict(self, action: Move) -> None:
        self.motion_model.predict_grid(self._belief, action)

    def update(self, observation: Any) -> None:
        self._belief.update(self.observation_model.log_likelihood(observation))
        self._steps += 1

    @property
    def belief(self) -> GridBelief:
        return self._belief

    def summary(self) -> AgentState:
        return self._belief.summary(self._steps)
