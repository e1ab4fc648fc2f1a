"""A world that answers a tap at any pose with a recording of a random-pose data set near it."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.tasks.replay import ReplayTap
from activetouch.tasks.world import World


class PoseReplayWorld(World):
    """Replays recordings taken at random poses: a tap is a recording near the sensor's pose.

    The hidden state is a continuous "where" position (mm) and a "what"
    angle (degrees, periodic). A reset draws both uniformly (the position
    over the recorded range, the angle over the period); a move shifts the
    position (clipped to the recorded range) and the answer to a tap is a
    recording near the state in scaled pose space: the nearest, or one of
    the ``k`` nearest drawn uniformly. With ``fresh``, the answer is the
    one among the ``k`` nearest that the episode has used least (the
    nearest among equals): taps repeated at one pose get ``k`` different
    recordings before any comes again, as a real sensor never gives the same
    frame twice (one recording replayed again tells the filter nothing new
    while it counts as another independent tap), and never one further than
    the ``k``-th nearest. Distances are ``|Δx| / where_scale``
    and, for the angle, the chord ``period / π · sin(|Δθ| / 2 · 2π / period)
    / what_scale`` (the circular distance for small differences). Nuisance
    variables (the tap depth) are left as they were recorded.

    Parameters
    ----------
    where, what : array_like, shape (n,)
        The recorded position (mm) and angle (degrees) of each tap.
    features : array_like, shape (n, ...)
        The observation each recording yields.
    where_name, what_name : str
        Names of the variables in moves and true states.
    where_scale, what_scale : float
        Units of pose distance: a position difference of ``where_scale`` mm
        counts as much as an angle difference of ``what_scale`` degrees.
    k : int
        Recordings a tap is drawn from (1: always the nearest).
    period : float
        Period of the angle, degrees.
    fresh : bool
        Answer with the least used of the ``k`` nearest, not a random one.

    Examples
    --------
    >>> w = PoseReplayWorld([0.0, 1.0, 0.0], [0.0, 0.0, 90.0], np.eye(3))
    >>> tap = w.reset(np.random.default_rng(1))
    >>> w.true_state["position"] >= 0.0, tap.index in (0, 1, 2)
    (True, True)
    >>> w.tap_at(0.9, 5.0, np.random.default_rng(0)).index
    1
    """

    def __init__(
        self,
        where: ArrayLike,
        what: ArrayLike,
        features: ArrayLike,
        where_name: str = "position",
        what_name: str = "angle",
        where_scale: float = 1.0,
        what_scale: float = 10.0,
        k: int = 1,
        period: float = 360.0,
        fresh: bool = False,
    ) -> None:
        self.where = np.asarray(where, dtype=float).reshape(-1)
        self.what = np.asarray(what, dtype=float).reshape(-1)
        self.features = np.asarray(features, dtype=float)
        n = self.where.size
        if n == 0 or self.what.shape != (n,) or self.features.shape[0] != n:
            raise ValueError("where, what and features need one entry per recorded tap")
        if not (where_scale > 0 and what_scale > 0 and period > 0):
            raise ValueError("where_scale, what_scale and period must be > 0")
        if not 1 <= int(k) <= n:
            raise ValueError(f"k must be between 1 and the {n} recordings, got {k}")
        self.where_name, self.what_name = where_name, what_name
        self.where_scale, self.what_scale = float(where_scale), float(what_scale)
        self.k, self.period, self.fresh = int(k), float(period), bool(fresh)
        self.range = (float(self.where.min()), float(self.where.max()))
        from scipy.spatial import cKDTree  # here: importing scipy.spatial loads socket

        self._tree = cKDTree(self._embed(self.where, self.what))
        self._rng: np.random.Generator | None = None
        self._x = self._angle = 0.0
        self._used: dict[int, int] = {}  # recording -> taps it answered this episode

    def _embed(self, x: np.ndarray, angle: np.ndarray) -> np.ndarray:
        r = self.period / (2 * np.pi) / self.what_scale
        phi = np.radians(np.asarray(angle, dtype=float) * 360.0 / self.period)
        return np.stack(
            [np.asarray(x, float) / self.where_scale, r * np.cos(phi), r * np.sin(phi)], -1
        )

    def nearest(self, x: ArrayLike, angle: ArrayLike, k: int | None = None) -> np.ndarray:
        """Indices of the ``k`` recordings nearest each pose, nearest first, shape (m, k)."""
        k = self.k if k is None else int(k)
        _, idx = self._tree.query(self._embed(np.atleast_1d(x), np.atleast_1d(angle)), k=k)
        return np.asarray(idx).reshape(-1, k)

    def tap_at(self, x: float, angle: float, rng: np.random.Generator) -> ReplayTap:
        """A recording near ``(x mm, angle degrees)``: one of the ``k`` nearest."""
        idx = self.nearest(x, angle)[0]
        if self.fresh:
            uses = np.array([self._used.get(int(j), 0) for j in idx])
            i = int(idx[np.argmin(uses)])  # the least used, nearest first among equals
            self._used[i] = self._used.get(i, 0) + 1
        else:
            i = int(idx[rng.integers(idx.size)]) if idx.size > 1 else int(idx[0])
        return ReplayTap(self.features[i], i)

    def reset(self, rng: np.random.Generator) -> ReplayTap:
        self._rng, self._used = rng, {}
        self._x = float(rng.uniform(*self.range))
        self._angle = float(rng.uniform(-self.period / 2, self.period / 2))
        return self.tap_at(self._x, self._angle, rng)

    def set_state(self, state: Mapping[str, float], rng: np.random.Generator) -> ReplayTap:
        """Put the sensor at a given state (``{where: mm, what: degrees}``) and tap."""
        self._rng, self._used = rng, {}
        self._x = float(np.clip(state[self.where_name], *self.range))
        self._angle = float(state[self.what_name])
        return self.tap_at(self._x, self._angle, rng)

    def act(self, move: Move) -> ReplayTap:
        if self._rng is None:
            raise RuntimeError("reset the world before acting")
        self._x = float(np.clip(self._x + move.get(self.where_name), *self.range))
        return self.tap_at(self._x, self._angle, self._rng)

    @property
    def true_state(self) -> dict[str, float]:
        return {self.where_name: self._x, self.what_name: self._angle}
