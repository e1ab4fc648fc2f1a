"""A continuous Gaussian-mean observation model seen by a grid: each cell's mean likelihood."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs import GridAxis
from activetouch.estimators.base import ObservationModel, check_observation
from activetouch.estimators.gaussian_mean import GaussianMeanLikelihood


class MarginalGridLikelihood(ObservationModel):
    """The likelihood of a grid cell: a continuous model averaged over points inside the cell.

    A histogram filter whose cells are wider than the model resolves (10-degree
    angle classes) should not read the model at the cell centres only: the
    likelihood of a class is the mean likelihood over the states in it. Each
    cell is sampled at its centre plus ``offsets`` along each axis (e.g. five
    angles across a 10-degree class), and the mean is taken in probability
    (log-mean-exp). The predicted means are computed once, so a tap costs
    one squared distance per sample state.

    Parameters
    ----------
    model : GaussianMeanLikelihood
        The continuous model (e.g. a trained
        :class:`~activetouch.estimators.NeuralGaussianLikelihood`).
    axes : sequence of GridAxis
        The filter's grid, cells in C order.
    offsets : mapping of str to array_like, optional
        Sample offsets from the cell centre per axis (task units); the
        centre only by default.

    Examples
    --------
    >>> from activetouch.estimators.gaussian_mean import FunctionGaussianLikelihood
    >>> model = FunctionGaussianLikelihood(lambda s: s["position"][:, None], 0.01)
    >>> axes = [GridAxis("position", [0.0, 1.0, 2.0])]
    >>> m = MarginalGridLikelihood(model, axes, {"position": [-0.25, 0.0, 0.25]})
    >>> int(np.argmax(m.log_likelihood(np.array([1.1]))))
    1
    """

    def __init__(
        self,
        model: GaussianMeanLikelihood,
        axes: Sequence[GridAxis],
        offsets: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        self.model, self.axes = model, tuple(axes)
        offsets = dict(offsets or {})
        unknown = set(offsets) - {a.name for a in self.axes}
        if unknown:
            raise ValueError(f"offsets name axes the grid lacks: {sorted(unknown)}")
        centres = np.meshgrid(*[a.values for a in self.axes], indexing="ij")
        deltas = np.meshgrid(
            *[np.asarray(offsets.get(a.name, [0.0]), dtype=float) for a in self.axes],
            indexing="ij",
        )
        self.n_states = int(np.prod([len(a) for a in self.axes]))
        self.samples = int(deltas[0].size)
        states = {
            a.name: (c.reshape(-1, 1) + d.reshape(1, -1)).reshape(-1)
            for a, c, d in zip(self.axes, centres, deltas, strict=True)
        }
        self._mean = model.mean_observation(states).reshape(self.n_states, self.samples, -1)

    def log_likelihood(self, observation: Any, states: Any = None) -> np.ndarray:
        """Log of each cell's mean likelihood of one observation, shape (cells,)."""
        # the model says which values it predicts and how noisy they are (maybe per tap)
        z, var = self.model.observation_noise(check_observation(observation))
        if z.size != self._mean.shape[-1]:
            raise ValueError(
                f"observation has {z.size} values; the model has {self._mean.shape[-1]}"
            )
        sq = np.einsum("csd,d->cs", (self._mean - z) ** 2, 1.0 / var)
        from scipy.special import logsumexp  # on use: importing it loads socket (via pydoc)

        norm = -0.5 * float(np.sum(np.log(2 * np.pi * var)))
        ll = logsumexp(-0.5 * sq, axis=1) - np.log(self.samples) + norm
        return ll if states is None else ll[np.asarray(states, dtype=np.intp)]

    def log_likelihood_table(self, observations: ArrayLike) -> np.ndarray:
        """Log-likelihood of every observation under every cell, shape (n, cells)."""
        obs = np.asarray(observations, dtype=float)
        return np.stack([self.log_likelihood(z) for z in obs.reshape(len(obs), -1)])
