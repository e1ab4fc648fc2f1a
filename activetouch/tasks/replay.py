"""The offline Monte Carlo simulator of section 4.3.2: a world that replays recorded taps."""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.estimators import ObservationModel
from activetouch.tasks.world import World


class ReplayTap(np.ndarray):
    """A tap's features that also know which recorded tap they are (``index``).

    Estimators treat it as the plain array it is; a
    :class:`TabulatedLikelihood` uses ``index`` to look up a precomputed row.
    """

    index: int | None

    def __new__(cls, features: np.ndarray, index: int) -> ReplayTap:
        obj = np.asarray(features).view(cls)
        obj.index = int(index)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.index = None  # derived arrays (slices, arithmetic) are no longer that tap


class TabulatedLikelihood(ObservationModel):
    """A discrete observation model with every replayed tap's log-likelihood precomputed.

    ``table[i]`` is the log-likelihood of recorded tap ``i`` under every
    state, computed once per (dataset, likelihood) pair, so that an episode
    step is a row look-up. Observations that are not :class:`ReplayTap` (or
    lost their index) fall back to the wrapped model.

    Parameters
    ----------
    model : ObservationModel
        The discrete model the table was computed with.
    table : array_like, shape (n_taps, n_states)
        ``model.log_likelihood_table(features)``.
    """

    def __init__(self, model: ObservationModel, table: ArrayLike) -> None:
        t = np.asarray(table, dtype=float)
        if model.n_states is None or t.ndim != 2 or t.shape[1] != model.n_states:
            raise ValueError(
                f"table has shape {t.shape}; expected (n_taps, {model.n_states}) for this model"
            )
        self.model = model
        self.table = t
        self.n_states = model.n_states

    def log_likelihood(self, observation: Any, states: Any = None) -> np.ndarray:
        index = getattr(observation, "index", None)
        if index is None:
            return self.model.log_likelihood(observation, states)
        row = self.table[index]
        return row if states is None else row[np.asarray(states, dtype=np.intp)]


class ReplayWorld(World):
    """Returns a recorded test tap for the sensor's true state.

    The hidden state is a class of the "what" variable (object or angle)
    and a continuous "where" position (mm). A reset draws the class
    uniformly and the position uniformly from the recorded positions; a move
    shifts the position (clipped to the recorded range: the sensor cannot
    leave the data) and the next tap is a recording at the nearest recorded
    position, drawn at random when there are several.

    With ``groups``, the tap is drawn instead from all the recordings of
    the class in the group of the nearest position, e.g. the estimator's
    "where" cell: the reading of a discretised state, as the dissertation's
    Monte Carlo simulator samples them (section 4.3.2). The difference
    matters to an episode that taps one place again and again: with the
    nearest recording it sees the same tap each time, with a group of
    several recordings it sees different ones.

    Parameters
    ----------
    where : array_like, shape (n,)
        Recorded "where" position of each test tap, mm.
    what : array_like, shape (n,)
        Recorded "what" value of each test tap (class id or angle).
    features : array_like, shape (n, ...)
        The observation each tap yields (what the estimator sees).
    where_name, what_name : str
        Names of the two variables in moves and true states.
    groups : array_like of int, shape (n,), optional
        A label per recorded tap (the same for all taps at one position)
        that groups positions to draw recordings from; ``None``: the
        nearest recorded position only.

    Examples
    --------
    >>> w = ReplayWorld([0.0, 1.0, 0.0, 1.0], [0, 0, 1, 1], np.eye(4))
    >>> tap = w.reset(np.random.default_rng(0))
    >>> tap.index, w.true_state
    (3, {'position': 1.0, 'object': 1.0})
    >>> w.act(Move({"position": -0.8})).index, w.true_state["position"]
    (2, 0.19999999999999996)
    """

    def __init__(
        self,
        where: ArrayLike,
        what: ArrayLike,
        features: ArrayLike,
        where_name: str = "position",
        what_name: str = "object",
        groups: ArrayLike | None = None,
    ) -> None:
        where = np.asarray(where, dtype=float)
        what = np.asarray(what, dtype=float)
        self.features = np.asarray(features, dtype=float)
        n = where.shape[0]
        if where.shape != (n,) or what.shape != (n,) or self.features.shape[0] != n or n == 0:
            raise ValueError("where, what and features need one entry per recorded tap")
        self.where_name, self.what_name = where_name, what_name
        self.positions, where_idx = np.unique(where, return_inverse=True)
        self.classes, what_idx = np.unique(what, return_inverse=True)
        counts = np.zeros((self.classes.size, self.positions.size), dtype=np.intp)
        np.add.at(counts, (what_idx, where_idx), 1)
        if np.any(counts == 0):
            raise ValueError("every (what, where) pair needs at least one recorded tap")
        self.repeats = counts
        if groups is None:
            group_of = np.arange(self.positions.size)
        else:
            labels = np.asarray(groups)
            if labels.shape != (n,):
                raise ValueError(f"groups needs one label per recorded tap, got {labels.shape}")
            labels = np.unique(labels, return_inverse=True)[1].reshape(n)
            group_of = np.zeros(self.positions.size, dtype=np.intp)
            group_of[where_idx] = labels
            if np.any(group_of[where_idx] != labels):
                raise ValueError("groups must give every tap at one position the same label")
        # recordings grouped by (class, group): a position, or a group of positions
        self._group_of = group_of
        self._n_groups = int(group_of.max()) + 1
        group_idx = group_of[where_idx]
        sizes = np.zeros((self.classes.size, self._n_groups), dtype=np.intp)
        np.add.at(sizes, (what_idx, group_idx), 1)
        order = np.lexsort((where_idx, group_idx, what_idx))
        starts = np.zeros(sizes.size + 1, dtype=np.intp)
        starts[1:] = np.cumsum(sizes.ravel())
        self._order, self._starts, self._sizes = order, starts, sizes.ravel()
        self._position_list = self.positions.tolist()
        self._group_list, self._size_list = group_of.tolist(), self._sizes.tolist()
        self._order_list, self._start_list = order.tolist(), starts.tolist()
        self._rng: np.random.Generator | None = None
        self._x = 0.0
        self._k = 0

    def lookup(self, classes: ArrayLike, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Recorded tap indices for class indices and positions (vectorised).

        Parameters
        ----------
        classes : array_like of int, shape (m,)
            Indices into :attr:`classes`.
        x : array_like, shape (m,)
            Positions, mm (clipped to the recorded range).
        u : array_like, shape (m,)
            Uniform draws in [0, 1) that pick among the recordings of the
            same state (or group), in order of position (ignored where there
            is one).
        """
        k = np.asarray(classes, dtype=np.intp)
        group = k * self._n_groups + self._group_of[self.nearest(x)]
        count = self._sizes[group]
        pick = np.minimum((np.asarray(u, dtype=float) * count).astype(np.intp), count - 1)
        return self._order[self._starts[group] + pick]

    def lookup_tables(
        self,
    ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray, np.ndarray, np.ndarray]:
        """The arrays :meth:`lookup` reads, for compiled engines that do its look-up per tap.

        Every array is C-contiguous, float64 or intp as below, so it can go to a
        compiled kernel as it is.

        Returns
        -------
        positions : ndarray, shape (p,)
            :attr:`positions`, sorted, mm.
        group_of : ndarray of intp, shape (p,)
            The group of each position.
        n_groups : int
            Groups per class.
        sizes, starts : ndarray of intp, shape (classes * groups,) and one more
            Recordings of each (class, group) pair, and where they start in ``order``.
        order : ndarray of intp, shape (n,)
            Recorded tap indices sorted by (class, group, position).
        """
        return (
            np.ascontiguousarray(self.positions, dtype=float),
            np.ascontiguousarray(self._group_of, dtype=np.intp),
            int(self._n_groups),
            np.ascontiguousarray(self._sizes, dtype=np.intp),
            np.ascontiguousarray(self._starts, dtype=np.intp),
            np.ascontiguousarray(self._order, dtype=np.intp),
        )

    def nearest(self, x: ArrayLike) -> np.ndarray:
        """Index of the recorded position nearest to each ``x``."""
        p = self.positions
        if p.size == 1:
            return np.zeros(np.shape(x), dtype=np.intp)
        j = np.clip(np.searchsorted(p, x), 1, p.size - 1)
        return np.where(np.abs(x - p[j - 1]) <= np.abs(p[j] - x), j - 1, j).astype(np.intp)

    def clip(self, x: ArrayLike) -> np.ndarray:
        """Positions clipped to the recorded range, mm."""
        return np.clip(x, self.positions[0], self.positions[-1])

    def reset(self, rng: np.random.Generator) -> ReplayTap:
        self._rng = rng
        self._k = int(rng.integers(self.classes.size))
        self._x = float(self.positions[rng.integers(self.positions.size)])
        return self._tap()

    def act(self, move: Move) -> ReplayTap:
        if self._rng is None:
            raise RuntimeError("reset the world before acting")
        x, p = self._x + move.get(self.where_name), self._position_list
        x = x if x > p[0] else p[0]  # np.clip's comparisons, in its order
        self._x = x if x < p[-1] else p[-1]
        return self._tap()

    def _tap(self) -> ReplayTap:
        # lookup() for one tap in plain Python: the same comparisons and products, without
        # a dozen array calls per tap
        x, p = self._x, self._position_list
        j = min(max(bisect.bisect_left(p, x), 1), len(p) - 1) if len(p) > 1 else 0
        if j and abs(x - p[j - 1]) <= abs(p[j] - x):
            j -= 1
        group = self._k * self._n_groups + self._group_list[j]
        count = self._size_list[group]
        pick = min(int(self._rng.random() * count), count - 1)
        i = self._order_list[self._start_list[group] + pick]
        return ReplayTap(self.features[i], i)

    @property
    def true_state(self) -> dict[str, float]:
        return {self.where_name: self._x, self.what_name: float(self.classes[self._k])}
