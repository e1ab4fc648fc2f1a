"""What particle and Gaussian beliefs share: weighted elements over a mixed state space."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs.agent_state import AgentState
from activetouch.beliefs.state_space import ContinuousVariable, DiscreteVariable, StateSpace


def check_log_weights(lw: np.ndarray, what: str, n: int) -> None:
    """Raise ``ValueError`` unless ``lw`` has shape ``(n,)`` and no NaN or ``+inf``."""
    if lw.shape != (n,):
        raise ValueError(f"{what} has shape {lw.shape}; expected ({n},), one per element")
    if np.any(np.isnan(lw)):
        raise ValueError(f"{what} contains NaN")
    if np.any(lw == np.inf):
        raise ValueError(f"{what} contains +inf")


def normalise_log_weights(lw: np.ndarray, what: str) -> np.ndarray:
    """``lw`` shifted so that its exponentials sum to 1; ``ValueError`` if all are ``-inf``."""
    m = np.max(lw)
    if not np.isfinite(m):
        raise ValueError(f"{what}: every weight is zero (all log weights are -inf)")
    return lw - (m + np.log(np.sum(np.exp(lw - m))))


def initial_log_weights(log_weights: ArrayLike | None, n: int) -> np.ndarray:
    """Normalised log weights of ``n`` elements from unnormalised ones (uniform if None)."""
    if log_weights is None:
        return np.full(n, -np.log(n))
    lw = np.array(log_weights, dtype=float)
    check_log_weights(lw, "log_weights", n)
    return normalise_log_weights(lw, "log_weights")


class MixedBelief(ABC):
    """A belief made of weighted elements (particles, Gaussian components) over a state space.

    Every element carries one value of each discrete variable, so a discrete
    marginal is a weighted count; subclasses say how a continuous variable's
    estimate and its probability are found (:meth:`mode`). :meth:`summary`
    builds the agent state from both, per variable, like
    :meth:`GridBelief.summary <activetouch.beliefs.GridBelief.summary>`.
    """

    space: StateSpace
    _index_cache: dict[str, np.ndarray]
    """Subclasses start it empty: discrete values never change, only weights do."""

    @property
    @abstractmethod
    def weights(self) -> np.ndarray:
        """Normalised weights of the elements, shape ``(n,)``."""

    def _weights(self) -> np.ndarray:
        """The weights for reading only (subclasses may cache them)."""
        return self.weights

    @abstractmethod
    def _discrete_values(self, name: str) -> np.ndarray:
        """Value of discrete variable ``name`` for every element, shape ``(n,)``."""

    @abstractmethod
    def mode(self, name: str) -> tuple[float, float]:
        """Estimate of a continuous variable and the mass within ``± resolution / 2`` of it."""

    def marginal(self, name: str) -> np.ndarray:
        """Marginal probabilities of a discrete variable, shape ``(len(values),)``."""
        var = self._variable(name, DiscreteVariable)
        if name not in self._index_cache:
            self._index_cache[name] = var.index_of(self._discrete_values(name))
        idx = self._index_cache[name]
        return np.bincount(idx, weights=self._weights(), minlength=var.values.size)

    def summary(self, step: int) -> AgentState:
        """The agent state: per-variable marginal MAP estimate and its probability.

        A discrete variable's estimate is its most probable value and the
        probability that value's marginal; a continuous variable's come from
        :meth:`mode`.
        """
        est, prob = {}, {}
        for var in self.space:
            if isinstance(var, DiscreteVariable):
                p = self.marginal(var.name)
                k = int(np.argmax(p))
                est[var.name], prob[var.name] = float(var.values[k]), float(p[k])
            else:
                est[var.name], prob[var.name] = self.mode(var.name)
            prob[var.name] = min(prob[var.name], 1.0)  # sums of weights can exceed 1 by an ulp
        return AgentState(est, prob, step)

    def _variable(self, name: str, kind: type) -> DiscreteVariable | ContinuousVariable:
        var = self.space[name]
        if isinstance(var, kind):
            return var
        if isinstance(var, DiscreteVariable):
            raise ValueError(f"{name!r} is a discrete variable; use marginal()")
        raise ValueError(f"{name!r} is a continuous variable; use mode() or mean()")
