"""KLD-sampling: a particle count adapted to how spread the belief is (Fox 2003)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from activetouch.beliefs import ContinuousVariable, StateSpace


@dataclass(frozen=True)
class KLDSampling:
    """How many particles a resampling keeps, by Fox's KL-distance bound.

    D. Fox, "Adapting the sample size in particle filters through
    KLD-sampling", IJRR 22(12), 2003: with the state space divided into
    bins, ``n`` samples from a belief that occupies ``k`` bins keep the
    Kullback-Leibler distance between the sample's and the true binned
    distribution below ``epsilon`` with probability ``1 - delta`` when

        n >= (k - 1) / (2 epsilon) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z)^3

    (the Wilson-Hilferty approximation of the chi-square quantile), ``z``
    the standard normal ``1 - delta`` quantile. A belief spread over the
    whole space gets many particles, one gathered into a few bins few.

    The bins here are the state space's own cells: one per discrete value
    and ``resolution`` wide along each continuous variable (the width a
    decision threshold refers to). As in Fox's algorithm the particles are
    drawn one by one from the predicted belief until their count meets the
    bound for the bins they occupy; :meth:`count` does this for a batch of
    already drawn (resampled and moved) particles, taking the shortest
    prefix that meets it.

    Parameters
    ----------
    epsilon : float
        Bound on the KL distance (Fox: 0.01-0.2; 0.05 here by default).
    delta : float
        Probability that the bound fails (Fox: 0.01).
    n_min : int
        Fewest particles kept, whatever the bound (Fox's runs used a few
        tens; fewer than the bins a respawned fraction can reach makes the
        count itself noisy).

    Examples
    --------
    >>> kld = KLDSampling(epsilon=0.05, delta=0.01)
    >>> [int(kld.bound(k)) for k in (2, 10, 100)]
    [65, 216, 1346]
    """

    epsilon: float = 0.05
    delta: float = 0.01
    n_min: int = 50

    def __post_init__(self) -> None:
        if not (self.epsilon > 0 and 0 < self.delta < 1 and self.n_min >= 1):
            raise ValueError(
                "KLDSampling needs epsilon > 0, 0 < delta < 1 and n_min >= 1, got "
                f"epsilon={self.epsilon}, delta={self.delta}, n_min={self.n_min}"
            )

    def bound(self, k: np.ndarray | int) -> np.ndarray:
        """Fox's sample size for ``k`` occupied bins (``1`` for ``k <= 1``), as floats."""
        k = np.asarray(k, dtype=float)
        z = NormalDist().inv_cdf(1.0 - self.delta)
        a = 2.0 / (9.0 * np.maximum(k - 1.0, 1.0))
        n = (k - 1.0) / (2.0 * self.epsilon) * (1.0 - a + np.sqrt(a) * z) ** 3
        return np.where(k > 1, n, 1.0)

    def count(self, space: StateSpace, states: Mapping[str, np.ndarray]) -> int:
        """The shortest prefix of ``states`` (``(n,)`` arrays) that meets the bound.

        At least :attr:`n_min` and at most ``n``, the number of states given.
        """
        columns = []
        for v in space:
            x = np.asarray(states[v.name], dtype=float)
            if isinstance(v, ContinuousVariable):
                columns.append(np.floor((x - v.low) / v.resolution).astype(np.int64))
            else:
                columns.append(v.index_of(x).astype(np.int64))
        # one integer per bin (mixed radix over the occupied ranges): a 1-D unique is
        # far cheaper than np.unique(axis=0) on the columns
        keys = np.zeros(columns[0].size, dtype=np.int64)
        for c in columns:
            c = c - c.min()
            keys = keys * (int(c.max()) + 1) + c
        n = keys.size
        _, first = np.unique(keys, return_index=True)
        new_bin = np.zeros(n, dtype=bool)
        new_bin[first] = True
        bins = np.cumsum(new_bin)  # bins occupied by the first 1, 2, ... particles
        size = np.arange(1, n + 1)
        enough = np.flatnonzero((size >= self.bound(bins)) & (size >= self.n_min))
        return int(size[enough[0]]) if enough.size else n
