"""The roles of a Bayesian filter (Table 3.1): estimator, observation model, motion model."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.beliefs import AgentState, GridBelief

States = Mapping[str, np.ndarray]
"""Continuous states: one ``(n,)`` array of values per state variable."""


def check_observation(observation: ArrayLike, ndim: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``observation`` as a float array, or raise ``ValueError`` if it is unusable.

    Parameters
    ----------
    observation : array_like
        A sensor reading.
    ndim : tuple of int, optional
        Acceptable numbers of dimensions.
    """
    obs = np.asarray(observation, dtype=float)
    if ndim is not None and obs.ndim not in ndim:
        raise ValueError(
            f"observation has {obs.ndim} dimension(s) (shape {obs.shape}); expected {ndim}"
        )
    if not np.all(np.isfinite(obs)):
        raise ValueError("observation contains NaN or infinite values")
    return obs


class ObservationModel(ABC):
    """The observation probability ``p(z | x)`` (Table 3.1, line 4).

    Discrete models (histogram, Gaussian per class) are fitted on a numbered
    set of states and evaluate an observation against all of them at once;
    continuous models (neural Gaussian) evaluate against arbitrary state
    values. Subclass this and implement :meth:`log_likelihood` to plug a new
    model into an existing filter.
    """

    n_states: int | None = None
    """Number of discrete states, or ``None`` for a continuous model."""

    @abstractmethod
    def log_likelihood(self, observation: ArrayLike, states: Any = None) -> np.ndarray:
        """Log-likelihood of one observation under each state.

        Parameters
        ----------
        observation : array_like
            One sensor reading in the model's feature layout.
        states : array of int or mapping of str to ndarray, optional
            For a discrete model, indices of the states to evaluate (default:
            all :attr:`n_states`, in index order). For a continuous model, a
            mapping from variable name to ``(n,)`` arrays of state values.

        Returns
        -------
        ndarray, shape (n,)
            Log-likelihood per state (natural log, up to a constant shared by
            all states).
        """

    def prepare(self, states: Any) -> Any:
        """States in the form :meth:`log_likelihood` evaluates fastest, for reuse.

        A filter that evaluates many observations against one fixed set of
        states (a particle filter's fixed prior) prepares them once and
        passes the result as ``states``. By default the states themselves;
        a model overrides this to do its per-state work ahead (for example
        :meth:`NeuralGaussianLikelihood.prepare`).
        """
        return states

    def log_likelihood_table(self, observations: ArrayLike) -> np.ndarray:
        """Log-likelihood of many observations under every discrete state.

        Parameters
        ----------
        observations : array_like, shape (m, ...)
            A stack of observations.

        Returns
        -------
        ndarray, shape (m, n_states)
        """
        if self.n_states is None:
            raise ValueError("a continuous observation model has no state table")
        return np.stack([self.log_likelihood(o) for o in observations])


class MotionModel(ABC):
    """The state transition ``p(x' | x, u)`` of an action (Table 3.1, line 3)."""

    @abstractmethod
    def move(self, states: States, action: Move, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Sample successor states for a batch of states (particle filters).

        Parameters
        ----------
        states : mapping of str to ndarray
            ``(n,)`` values per state variable.
        action : Move
            The move just executed.
        rng : numpy.random.Generator
            Source of randomness for stochastic models.

        Returns
        -------
        dict of str to ndarray
            The moved states, same keys and shapes.
        """

    def predict_grid(self, belief: GridBelief, action: Move) -> None:
        """Apply the transition to a grid belief in place (histogram filters).

        Models that cannot act on a grid leave this unimplemented.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot predict a grid belief")

    def transition_moments(self, action: Move) -> tuple[dict[str, float], dict[str, float]]:
        """Mean displacement and noise variance of an additive Gaussian transition (Kalman filters).

        For ``x'_v = x_v + d_v + e_v`` with independent ``e_v ~ N(0, s_v)``,
        return ``({v: d_v}, {v: s_v})`` for the variables the action changes
        (task units, squared units). Models that are not additive Gaussian
        leave this unimplemented.
        """
        raise NotImplementedError(f"{type(self).__name__} is not an additive Gaussian transition")


def check_generator(rng: Any, who: str) -> np.random.Generator:
    """Return ``rng`` if it is a ``numpy.random.Generator``, else raise ``TypeError``."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"{who}.reset needs the episode's numpy.random.Generator: call reset(rng), "
            f"got {type(rng).__name__}"
        )
    return rng


class StateEstimator(ABC):
    """A recursive Bayesian filter that turns moves and observations into an agent state.

    The documented way to add an estimator is to subclass this and implement
    :meth:`reset`, :meth:`predict`, :meth:`update`, :attr:`belief` and
    :meth:`summary` (dissertation Figure 3.3, "state estimator").

    The reset contract, the same for every estimator:

    - ``reset(rng)`` starts an episode and takes the episode's
      ``numpy.random.Generator`` (anything else is a ``TypeError``, see
      :func:`check_generator`); :func:`~activetouch.tasks.run_episode` calls
      it before the first update of every episode.
    - An estimator that draws (particles) keeps ``rng`` as its only source
      of randomness and raises ``RuntimeError`` if used before a reset; a
      deterministic one ignores ``rng`` and is at its prior once built.
    - A reset discards everything before it: after ``reset`` the summary's
      step count is 0, and the same predicts and updates after resets with
      equally seeded generators give identical beliefs.

    :func:`activetouch.testing.check_state_estimator` checks these rules.
    """

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> None:
        """Return to the prior belief at the start of an episode (see the reset contract)."""

    @abstractmethod
    def predict(self, action: Move) -> None:
        """Motion-model step: account for a move just made."""

    @abstractmethod
    def update(self, observation: ArrayLike) -> None:
        """Observation-model step: absorb one sensor reading."""

    @property
    @abstractmethod
    def belief(self) -> Any:
        """The current belief (grid, particles, Gaussian...)."""

    @abstractmethod
    def summary(self) -> AgentState:
        """The agent state ``<x_MAP, P(x_MAP)>`` of the current belief."""


def check_training_set(
    taps: ArrayLike, state_index: ArrayLike, n_states: int | None = None
) -> tuple[np.ndarray, np.ndarray, int]:
    """Validate a training set for a discrete observation model.

    Parameters
    ----------
    taps : array_like, shape (n, ...)
        One feature array per training tap.
    state_index : array_like of int, shape (n,)
        The discrete state each tap was recorded in.
    n_states : int, optional
        Number of states; defaults to ``max(state_index) + 1``.

    Returns
    -------
    taps : ndarray of float
    state_index : ndarray of intp
    n_states : int
    """
    x = np.asarray(taps, dtype=float)
    idx = np.asarray(state_index)
    if x.ndim < 2 or x.shape[0] == 0:
        raise ValueError(f"training taps must have shape (n, ...) with n > 0, got {x.shape}")
    if idx.shape != (x.shape[0],):
        raise ValueError(
            f"state_index has shape {idx.shape}; expected ({x.shape[0]},), one per tap"
        )
    if not np.issubdtype(idx.dtype, np.integer):
        if not np.all(np.equal(np.mod(idx, 1), 0)):
            raise ValueError("state_index must hold integer state indices")
    idx = idx.astype(np.intp)
    if not np.all(np.isfinite(x)):
        raise ValueError("training taps contain NaN or infinite values")
    if idx.min() < 0:
        raise ValueError("state_index must be >= 0")
    n = int(idx.max()) + 1 if n_states is None else int(n_states)
    if idx.max() >= n:
        raise ValueError(f"state_index holds {idx.max()}, outside the {n} states")
    missing = np.setdiff1d(np.arange(n), idx)
    if missing.size:
        raise ValueError(
            f"{missing.size} of {n} states have no training taps (first: {missing[:5].tolist()})"
        )
    return x, idx, n
