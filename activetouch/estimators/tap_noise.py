"""A Gaussian observation model whose noise each tap reads from its own auxiliary values."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.estimators.base import check_observation
from activetouch.estimators.gaussian_mean import GaussianMeanLikelihood


def _bin(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.searchsorted(edges, values, side="right")


class BinnedNoise:
    """Noise variance of an observation's values, looked up in bins of some of its values.

    Fitted on training observations and their residuals from a model's
    mean: the observations are binned at the quantiles of the chosen values
    (``by``), and each bin's variance is its mean squared residual, shrunk
    towards the overall one by ``prior`` pseudo-observations (a sparse bin
    does not get a wild variance). Calling it on observations returns their
    variances.

    Parameters
    ----------
    by : sequence of int
        Indices of the observation values that select the bin (none: one
        variance for all).
    edges : sequence of ndarray
        Inner bin edges of each of them.
    variance : ndarray, shape (bins..., D)
        Variance per bin and per modelled value.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> obs = rng.uniform(0, 1, (4000, 1))
    >>> residuals = rng.normal(0, 1, (4000, 1)) * np.where(obs < 0.5, 1.0, 3.0)
    >>> noise = BinnedNoise.fit(obs, residuals, by=[0], bins=[2])
    >>> noise(np.array([[0.2], [0.9]])).round(0).ravel().tolist()
    [1.0, 9.0]
    """

    def __init__(self, by: Sequence[int], edges: Sequence[ArrayLike], variance: ArrayLike) -> None:
        self.by = tuple(int(i) for i in by)
        self.edges = tuple(np.sort(np.asarray(e, dtype=float).reshape(-1)) for e in edges)
        self.variance = np.asarray(variance, dtype=float)
        shape = tuple(e.size + 1 for e in self.edges)
        if len(self.by) != len(self.edges) or self.variance.shape[:-1] != shape:
            raise ValueError(
                f"need one edge array per value in by and a variance of shape {shape} + (D,), "
                f"got {len(self.by)} values, {len(self.edges)} edge arrays, "
                f"variance {self.variance.shape}"
            )
        if not np.all(np.isfinite(self.variance)) or np.any(self.variance <= 0):
            raise ValueError("the variances must be finite and > 0")

    @classmethod
    def fit(
        cls,
        observations: ArrayLike,
        residuals: ArrayLike,
        by: Sequence[int],
        bins: Sequence[int],
        prior: float = 5.0,
    ) -> BinnedNoise:
        """Bins at the quantiles of ``observations[:, by]``; each bin's mean squared residual.

        Parameters
        ----------
        observations : array_like, shape (n, V)
            Training observations (all their values).
        residuals : array_like, shape (n, D)
            Each one's modelled values minus the model's mean at its true state.
        by : sequence of int
            Observation values that select the bin.
        bins : sequence of int
            Bins along each of them (quantiles, so equally full).
        prior : float
            Pseudo-observations of the overall variance added to every bin.
        """
        obs = np.asarray(observations, dtype=float)
        res = np.asarray(residuals, dtype=float)
        if obs.ndim != 2 or res.ndim != 2 or len(obs) != len(res) or len(obs) == 0:
            raise ValueError(
                f"need (n, V) observations and (n, D) residuals, got {obs.shape} and {res.shape}"
            )
        if len(by) != len(bins) or any(int(b) < 1 for b in bins):
            raise ValueError(f"need one bin count >= 1 per value in by, got by={by}, bins={bins}")
        if prior < 0:
            raise ValueError(f"prior must be >= 0, got {prior}")
        edges = [
            np.quantile(obs[:, i], np.linspace(0, 1, int(b) + 1)[1:-1])
            for i, b in zip(by, bins, strict=True)
        ]
        shape = tuple(int(b) for b in bins)
        index = [_bin(obs[:, i], e) for i, e in zip(by, edges, strict=True)]
        cell = np.ravel_multi_index(index, shape) if index else np.zeros(len(obs), dtype=int)
        sq = res**2
        n_cells = int(np.prod(bins))
        total = np.zeros((n_cells, res.shape[1]))
        np.add.at(total, cell, sq)
        count = np.bincount(cell, minlength=n_cells)[:, None]
        var = (total + prior * sq.mean(0)) / (count + prior)
        return cls(by, edges, var.reshape((*shape, res.shape[1])))

    def __call__(self, observations: ArrayLike) -> np.ndarray:
        """Variance of the modelled values of each observation, shape (n, D)."""
        obs = np.atleast_2d(np.asarray(observations, dtype=float))
        index = tuple(_bin(obs[:, i], e) for i, e in zip(self.by, self.edges, strict=True))
        # no bins (``by`` empty): one variance for every observation
        return np.broadcast_to(self.variance[index], (len(obs), self.variance.shape[-1]))


class TapNoiseLikelihood(GaussianMeanLikelihood):
    """``N(z[:D]; h(x), diag(r(z)))``: a mean model, with each observation's own noise.

    An observation holds ``D`` values that ``model`` predicts and any number
    of auxiliary values after them (a tap's predicted depth, say) that are
    not modelled but say how noisy the tap is: ``noise(z)`` gives the
    variance of the modelled values. A shallow tap's angle is uncertain, so
    its likelihood is broad and a deep tap outweighs it. The auxiliary
    values' own density is taken as independent of the state (the tap
    depth is drawn independently of the edge's pose), so it drops out of
    the posterior.

    Parameters
    ----------
    model : GaussianMeanLikelihood
        Predicts the first ``D`` observation values.
    noise : callable
        ``noise(observations (n, V)) -> (n, D)`` variances, e.g. a fitted
        :class:`BinnedNoise`.
    dims : int
        ``D``, the observation values the model predicts.

    Examples
    --------
    >>> from activetouch.estimators.gaussian_mean import FunctionGaussianLikelihood
    >>> mean = FunctionGaussianLikelihood(lambda s: s["x"][:, None], 1.0)
    >>> m = TapNoiseLikelihood(mean, lambda z: np.exp(z[:, 1:]), dims=1)
    >>> states = {"x": np.array([0.0, 1.0])}
    >>> noisy, clear = m.log_likelihood([0.0, 3.0], states), m.log_likelihood([0.0, 0.0], states)
    >>> bool(np.ptp(noisy) < np.ptp(clear))
    True
    """

    def __init__(self, model: GaussianMeanLikelihood, noise: Any, dims: int) -> None:
        if not callable(noise):
            raise TypeError(f"noise must be callable, got {type(noise).__name__}")
        if int(dims) < 1:
            raise ValueError(f"dims must be >= 1, got {dims}")
        self.model, self.noise, self.dims = model, noise, int(dims)

    def mean_observation(self, states: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.model.mean_observation(states)

    @property
    def noise_variance(self) -> np.ndarray:
        """The model's own (average) noise; each observation's is :meth:`observation_noise`'s."""
        return self.model.noise_variance

    def observation_noise(self, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """The modelled values of one observation and their variance, shapes (D,) and (D,)."""
        z = check_observation(observation).reshape(-1)
        if z.size < self.dims:
            raise ValueError(
                f"observation has {z.size} values; the model predicts the first {self.dims}"
            )
        var = np.asarray(self.noise(z[None]), dtype=float).reshape(-1)
        if var.shape != (self.dims,) or not np.all(var > 0):
            raise ValueError(f"noise returned {var.tolist()}; expected {self.dims} values > 0")
        return z[: self.dims], var

    def log_likelihood(self, observation: Any, states: Any = None) -> np.ndarray:
        """Gaussian log density of the observation's modelled values under each state, (n,)."""
        if not isinstance(states, Mapping):
            raise ValueError(
                "TapNoiseLikelihood is continuous: pass the states as a mapping of variable "
                f"name to (n,) arrays, got {type(states).__name__}"
            )
        z, var = self.observation_noise(observation)
        d = self.model.mean_observation(states) - z
        return -0.5 * (np.einsum("ij,ij->i", d, d / var) + np.sum(np.log(2 * np.pi * var)))
