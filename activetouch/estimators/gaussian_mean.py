"""Gaussian observation models around a state-dependent mean: ``p(z | x) = N(z; h(x), R)``."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from activetouch.estimators.base import ObservationModel, States, check_observation


class GaussianMeanLikelihood(ObservationModel):
    """A continuous observation model ``N(z; h(x), diag(r))`` with a mean function ``h``.

    The observation is flattened to ``D`` values; ``h(x)`` is the expected
    observation in state ``x`` (:meth:`mean_observation`) and ``r`` the
    per-value noise variance (:attr:`noise_variance`). Particle filters use
    :meth:`log_likelihood`; Kalman filters use ``h`` and ``r`` directly
    (the unscented filter evaluates ``h`` at its sigma points). Subclasses
    implement :meth:`mean_observation` and :attr:`noise_variance`.
    """

    n_states = None

    @abstractmethod
    def mean_observation(self, states: States) -> np.ndarray:
        """Expected observation of each state, shape ``(n, D)`` (observation units).

        Parameters
        ----------
        states : mapping of str to ndarray
            ``(n,)`` values per state variable (task units).
        """

    @property
    @abstractmethod
    def noise_variance(self) -> np.ndarray:
        """Noise variance per observation value, shape ``(D,)``, or ``(1,)`` for all alike.

        In squared observation units.
        """

    def observation_noise(self, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """The modelled values of one observation and their noise variance, shapes (D,), (D,).

        By default the whole observation and :attr:`noise_variance`; a model
        whose noise depends on the observation itself overrides this (see
        :class:`~activetouch.estimators.tap_noise.TapNoiseLikelihood`).
        """
        z = check_observation(observation).reshape(-1)
        return z, np.broadcast_to(np.asarray(self.noise_variance, dtype=float), z.shape)

    def log_likelihood(self, observation: Any, states: Any = None) -> np.ndarray:
        """Gaussian log density of ``observation`` under each state, shape ``(n,)``."""
        if not isinstance(states, Mapping):
            raise ValueError(
                f"{type(self).__name__} is continuous: pass the states as a mapping of "
                f"variable name to (n,) arrays, got {type(states).__name__}"
            )
        z = check_observation(observation).reshape(-1)
        mu = self.mean_observation(states)
        if z.size != mu.shape[1]:
            raise ValueError(
                f"observation has {z.size} values; {type(self).__name__} expects {mu.shape[1]}"
            )
        var = np.broadcast_to(self.noise_variance, z.shape)
        d = mu - z
        return -0.5 * (np.einsum("ij,ij->i", d, d / var) + np.sum(np.log(2 * np.pi * var)))


class FunctionGaussianLikelihood(GaussianMeanLikelihood):
    """A Gaussian observation model around a mean function you supply.

    Parameters
    ----------
    mean : callable
        ``mean(states) -> (n, D)`` array: the noise-free observation of each
        state (e.g. a simulator, or :meth:`ToyWorld.mean
        <activetouch.tasks.ToyWorld.mean>`).
    variance : float or array_like of shape (D,)
        Noise variance per observation value (squared observation units).

    Examples
    --------
    >>> m = FunctionGaussianLikelihood(lambda s: np.stack([s["x"], 2 * s["x"]], 1), variance=1.0)
    >>> m.log_likelihood([1.0, 2.0], {"x": np.array([1.0, 0.0])}).round(4)
    array([-1.8379, -4.3379])
    """

    def __init__(self, mean: Callable[[States], Any], variance: Any) -> None:
        if not callable(mean):
            raise TypeError(f"mean must be callable, got {type(mean).__name__}")
        var = np.atleast_1d(np.asarray(variance, dtype=float))
        if var.ndim != 1 or not np.all(np.isfinite(var)) or np.any(var <= 0):
            raise ValueError("variance must be a positive number or a 1-D array of them")
        self._mean = mean
        self._variance = var

    def mean_observation(self, states: States) -> np.ndarray:
        n = np.asarray(next(iter(states.values()))).shape[0]
        mu = np.asarray(self._mean(states), dtype=float)
        if mu.ndim != 2 or mu.shape[0] != n:
            raise ValueError(f"the mean function returned shape {mu.shape}; expected ({n}, D)")
        if self._variance.size not in (1, mu.shape[1]):
            raise ValueError(
                f"the mean function returns {mu.shape[1]} values per state but the variance "
                f"has {self._variance.size}"
            )
        return mu

    @property
    def noise_variance(self) -> np.ndarray:
        return self._variance
