"""Particle beliefs: weighted samples over a mixed discrete/continuous state space."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs.mixed_belief import (
    MixedBelief,
    check_log_weights,
    initial_log_weights,
    normalise_log_weights,
)
from activetouch.beliefs.state_space import ContinuousVariable, DiscreteVariable, StateSpace


class ParticleBelief(MixedBelief):
    """A weighted particle set over a :class:`~activetouch.beliefs.StateSpace`, in log space.

    Each particle is one joint state (for example an object id and a
    position in mm, appendix B.2, or an angle in degrees and a position,
    B.3); weights are kept as normalised log weights so that products of
    many likelihoods never underflow.

    The agent-state summary (:meth:`summary`) reports, like
    :meth:`GridBelief.summary <activetouch.beliefs.GridBelief.summary>`, a
    per-variable marginal MAP estimate and its marginal probability:

    - a **discrete** variable: the value of largest marginal weight, and that weight;
    - a **continuous** variable (:meth:`mode`): the mode of the marginal
      found by mean-shift with a flat kernel of width ``resolution`` (which
      climbs the weighted kernel density estimate with an Epanechnikov
      kernel of half-width ``resolution / 2``), started from the centre of
      the most massive interval of that width; its probability is the
      marginal mass in ``[estimate - resolution / 2, estimate + resolution / 2)``.
      A threshold on it therefore means what the same threshold means on a
      grid with cells ``resolution`` wide (the mass of the MAP cell; on
      particles placed one per cell of such a grid, the two summaries
      agree), while the estimate itself is not quantised: once the
      particles gather in a cluster narrower than the resolution the
      estimate is that cluster's weighted mean. The marginal (not the mode
      given the best discrete hypothesis) is used, as for grids, so the
      estimate is the most probable value of that variable whatever the
      other variables are; use :meth:`condition` for the conditional one.

    Parameters
    ----------
    space : StateSpace
        The state variables.
    states : mapping of str to array_like
        ``(n,)`` values per variable of ``space``; periodic values are wrapped.
    log_weights : array_like, shape (n,), optional
        Unnormalised log weights (``-inf`` for a zero weight); uniform when omitted.

    Examples
    --------
    >>> from activetouch.beliefs import ContinuousVariable, DiscreteVariable, StateSpace
    >>> space = StateSpace(
    ...     [DiscreteVariable("object", [0, 1]), ContinuousVariable("position", 0, 10, 1.0)]
    ... )
    >>> b = ParticleBelief(space, {"object": [0, 1, 1, 1], "position": [2.0, 5.0, 5.2, 9.0]})
    >>> b.update(np.log([1.0, 2.0, 2.0, 1.0]))
    >>> b.marginal("object").round(4), round(b.ess(), 3)
    (array([0.1667, 0.8333]), 3.6)
    >>> b.mode("position")
    (5.1, 0.6666666666666666)
    """

    def __init__(
        self,
        space: StateSpace,
        states: Mapping[str, ArrayLike],
        log_weights: ArrayLike | None = None,
    ) -> None:
        # copies: the belief makes its arrays read-only, and must not do that to the caller's
        checked = {k: np.array(v) for k, v in space.check(states).items()}
        n = next(iter(checked.values())).size
        if n == 0:
            raise ValueError("a particle belief needs at least one particle")
        lw = initial_log_weights(log_weights, n)
        self._init(space, checked, lw)

    def _init(
        self,
        space: StateSpace,
        states: dict[str, np.ndarray],
        lw: np.ndarray,
        caches: tuple[dict, dict] | None = None,
    ) -> None:
        for x in states.values():
            x.setflags(write=False)
        self.space = space
        self._states = states
        self._log_w = lw
        self._weights_of: np.ndarray | None = None  # the log weights _weights_cache is of
        self._weights_cache = lw
        # What depends on the (read-only) states alone: discrete indices and, per
        # continuous variable, the sort order; shared by copies, which share the states.
        self._index_cache: dict[str, np.ndarray]
        self._order_cache: dict[str, tuple[np.ndarray, np.ndarray]]
        self._index_cache, self._order_cache = caches if caches is not None else ({}, {})

    @classmethod
    def _trusted(
        cls, space: StateSpace, states: dict[str, np.ndarray], lw: np.ndarray
    ) -> ParticleBelief:
        """A belief from states already checked against ``space`` and normalised log weights."""
        out = cls.__new__(cls)
        out._init(space, states, lw)
        return out

    # -- structure ---------------------------------------------------------
    def __len__(self) -> int:
        return self._log_w.size

    @property
    def states(self) -> Mapping[str, np.ndarray]:
        """Particle values per variable, ``(n,)`` read-only arrays (task units)."""
        return MappingProxyType(self._states)

    @property
    def log_weights(self) -> np.ndarray:
        """Normalised log weights, shape ``(n,)`` (read-only view)."""
        view = self._log_w.view()
        view.setflags(write=False)
        return view

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights, shape ``(n,)``, summing to 1."""
        return self._weights().copy()

    def _weights(self) -> np.ndarray:
        """``exp`` of the log weights, computed once per update (read-only; the log weights
        are replaced, never changed in place). The summary, its mode search and the next
        resampling all read them."""
        if self._weights_of is not self._log_w:
            w = np.exp(self._log_w)
            w.setflags(write=False)
            self._weights_cache, self._weights_of = w, self._log_w
        return self._weights_cache

    def copy(self) -> ParticleBelief:
        """An independent copy (the particle arrays are shared: they are read-only)."""
        out = ParticleBelief.__new__(ParticleBelief)
        out._init(
            self.space,
            dict(self._states),
            self._log_w.copy(),
            (self._index_cache, self._order_cache),
        )
        return out

    def take(self, indices: ArrayLike) -> ParticleBelief:
        """The particles at ``indices`` (repeats allowed), equally weighted: a resample."""
        idx = np.asarray(indices, dtype=np.intp)
        if idx.ndim != 1 or idx.size == 0:
            raise ValueError(f"indices must be a non-empty 1-D array, got shape {idx.shape}")
        if idx.min() < 0 or idx.max() >= len(self):
            raise ValueError(f"indices must be in [0, {len(self)}), got {idx.min()}..{idx.max()}")
        states = {k: v[idx] for k, v in self._states.items()}
        return ParticleBelief._trusted(self.space, states, np.full(idx.size, -np.log(idx.size)))

    def condition(self, **values: float) -> ParticleBelief:
        """The belief given discrete values, e.g. ``condition(object=2)``, renormalised.

        Raises ``ValueError`` if no particle with weight is left.
        """
        keep = np.ones(len(self), dtype=bool)
        for name, value in values.items():
            var = self._variable(name, DiscreteVariable)
            var.index_of(np.array([value]))
            keep &= self._states[name] == float(value)
        if not np.any(keep):
            raise ValueError(f"no particle has {values}")
        lw = normalise_log_weights(self._log_w[keep], f"conditioning on {values}")
        states = {k: v[keep] for k, v in self._states.items()}
        return ParticleBelief._trusted(self.space, states, lw)

    # -- statistics --------------------------------------------------------
    def ess(self) -> float:
        """Effective sample size ``1 / sum(w^2)``, in ``[1, n]``."""
        w = self._weights()
        return float(1.0 / np.dot(w, w))

    def mean(self) -> dict[str, float]:
        """Weighted mean of every continuous variable (the circular mean if periodic)."""
        w = self._weights()
        out = {}
        for var in self.space.continuous:
            x = self._states[var.name]
            if var.periodic:
                theta = 2 * np.pi * (x - var.low) / var.period
                angle = np.arctan2(np.dot(w, np.sin(theta)), np.dot(w, np.cos(theta)))
                out[var.name] = float(var.wrap(var.low + angle * var.period / (2 * np.pi)))
            else:
                out[var.name] = float(np.dot(w, x))
        return out

    def covariance(self) -> np.ndarray:
        """Weighted covariance of the continuous variables, ``(d, d)`` in space order.

        Deviations of a periodic variable are taken the short way round from
        its circular mean, which is the usual linearisation and is accurate
        while the particles cover well under half the circle.
        """
        w = self._weights()
        mean = self.mean()
        d = np.stack(
            [v.difference(self._states[v.name], mean[v.name]) for v in self.space.continuous]
        )
        return (d * w) @ d.T

    def mode(self, name: str) -> tuple[float, float]:
        """Marginal mode of a continuous variable and the mass within ``resolution / 2`` of it.

        See the class documentation for the definition.

        Returns
        -------
        estimate : float
            In the variable's units, wrapped into the range if periodic.
        probability : float
            Posterior mass in ``[estimate - resolution / 2, estimate + resolution / 2)``.
        """
        var = self._variable(name, ContinuousVariable)
        x, w = self._states[name], self._weights()
        half = var.resolution / 2
        if var.periodic and var.resolution >= var.period:
            return self.mean()[name], 1.0

        def window(m: float) -> np.ndarray:
            d = var.difference(x, m)
            return (d >= -half) & (d < half)

        if name not in self._order_cache:
            self._order_cache[name] = self._window_ranks(var, x)
        order, right = self._order_cache[name]
        if not var.periodic:
            return self._mean_shift_sorted(x, w, order, right, var.resolution / 2)
        m, inside = self._densest_window(var, x, w, order, right)
        # Flat-kernel mean-shift reaches a fixed point in finitely many steps; the
        # cap only guards against cycling between windows of equal mass.
        for _ in range(100):
            m = float(
                var.wrap(m + np.dot(w[inside], var.difference(x[inside], m)) / w[inside].sum())
            )
            now = window(m)
            # A window cannot lose all its mass to a shift, except by rounding when the
            # weight sits on one particle at its edge: then the shift has converged.
            if np.array_equal(now, inside) or not np.any(w[now] > 0):
                break
            inside = now
        return m, float(min(np.sum(w[inside]), 1.0))

    @staticmethod
    def _mean_shift_sorted(
        x: np.ndarray, w: np.ndarray, order: np.ndarray, right: np.ndarray, half: float
    ) -> tuple[float, float]:
        """:meth:`mode`'s mean-shift for a non-periodic variable, window by window in sorted order.

        The same numbers as the masks of the periodic path: ``x - m`` is
        non-decreasing in ``x`` (rounding is monotone), so the particles with
        ``-half <= x - m < half`` are a run ``[lo, hi)`` of the sorted
        particles, found by two binary searches instead of comparisons over
        all of them; each window's members are taken in index order, as a
        boolean mask takes them, so that the weighted means and masses are
        the same sums.
        """
        xs, ws = x[order], w[order]
        cum = np.concatenate([[0.0], np.cumsum(ws)])
        n = x.size
        lo = int(np.argmax(cum[right] - cum[:n]))
        hi = int(right[lo])
        m = float(xs[lo] + half)  # the densest window's centre, as in _densest_window
        members = np.sort(order[lo:hi])
        for _ in range(100):
            m = float(m + np.dot(w[members], x[members] - m) / w[members].sum())
            shifted = xs - m
            now = (
                int(np.searchsorted(shifted, -half, "left")),
                int(np.searchsorted(shifted, half, "left")),
            )
            if now == (lo, hi) or not (ws[now[0] : now[1]] > 0).any():
                break
            lo, hi = now
            members = np.sort(order[lo:hi])
        return m, float(min(np.sum(w[members]), 1.0))

    @staticmethod
    def _window_ranks(var: ContinuousVariable, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`_densest_window` needs of the states alone (cached per belief).

        ``order``, the stable argsort of ``x``, and ``right``: for the
        interval starting at each sorted particle, the rank one past its
        last member (in the doubled list of a periodic variable).
        """
        order = np.argsort(x, kind="stable")
        xs = x[order]
        if var.periodic:
            xs = np.concatenate([xs, xs + var.period])
        right = np.searchsorted(xs, xs[: x.size] + var.resolution, side="left")
        return order, right

    @staticmethod
    def _densest_window(
        var: ContinuousVariable, x: np.ndarray, w: np.ndarray, order: np.ndarray, right: np.ndarray
    ) -> tuple[float, np.ndarray]:
        """The interval ``[a, a + resolution)`` holding the most weight: its centre and members.

        Only intervals that start at a particle need checking: sliding any
        interval right until its left end meets a particle loses no mass. The
        members are found by rank, not by distance from the centre, which
        rounding could move a particle at the interval's edge out of.
        ``order`` and ``right`` come from :meth:`_window_ranks`.
        """
        xs, ws = x[order], w[order]
        if var.periodic:
            ws = np.concatenate([ws, ws])
        cum = np.concatenate([[0.0], np.cumsum(ws)])
        n = x.size
        best = int(np.argmax(cum[right] - cum[:n]))
        inside = np.zeros(n, dtype=bool)
        inside[order[np.arange(best, right[best]) % n]] = True
        return float(var.wrap(xs[best] + var.resolution / 2)), inside

    # -- operations --------------------------------------------------------
    def update(self, log_likelihood: ArrayLike) -> None:
        """Bayes update in place: add a log-likelihood per particle and renormalise.

        Parameters
        ----------
        log_likelihood : array_like, shape (n,)
            ``-inf`` is allowed for impossible particles; NaN and ``+inf`` are
            not. If every particle would be left with zero weight the update
            raises ``ValueError`` and the belief is unchanged.
        """
        ll = np.asarray(log_likelihood, dtype=float)
        check_log_weights(ll, "log-likelihood", len(self))
        new = self._log_w + ll
        if not np.any(new > -np.inf):
            raise ValueError(
                "every particle has zero weight after this observation (all log weights are "
                "-inf): it is impossible under every particle. Check the observation model, "
                "or respawn more particles"
            )
        self._log_w = normalise_log_weights(new, "after this observation")

    # -- internals ---------------------------------------------------------
    def _discrete_values(self, name: str) -> np.ndarray:
        return self._states[name]

    def __repr__(self) -> str:
        return f"ParticleBelief({len(self)} particles over {self.space!r}, ess={self.ess():.1f})"
