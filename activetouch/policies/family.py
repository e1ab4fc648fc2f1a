"""Policy families: parameter vector -> decision maker, with names, bounds, units, capabilities.

A task searches over a :class:`PolicyFamily`. The family says what its
parameters are (names, units, box) and builds the decision maker of one
parameter vector for the task's variables (:class:`PolicyContext`). It also
declares what a faster engine may rely on: :attr:`PolicyFamily.fast_path`
(the decision maker class its policies all are, with the parameters of
:meth:`PolicyFamily.engine_parameters`: :class:`~activetouch.policies.ActiveFocal`
moving in whole cells, which :mod:`activetouch.tasks.focal_batch` runs, or the
contour follower, which :mod:`activetouch.tasks.contour_batch` runs)
and :attr:`PolicyFamily.threshold_index` (one parameter is a decision
threshold and the moves do not depend on it). A family that declares
nothing runs on the generic loop, which is always correct.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from activetouch.policies.base import DecisionMaker, check_threshold
from activetouch.policies.focal import ActiveFocal
from activetouch.policies.passive import PassiveRandom, PassiveStationary


@dataclass(frozen=True)
class PolicyContext:
    """What a task tells a family about its variables.

    Attributes
    ----------
    where, what : str
        Names of the variable the policy moves along and the one it decides.
    max_steps : int or None
        Observations after which a decision is forced.
    resolution : float or None
        Moves are rounded to multiples of this (a grid filter's cell width), task units.
    where_range : (float, float) or None
        Range of the "where" variable, task units.
    """

    where: str = "position"
    what: str = "object"
    max_steps: int | None = None
    resolution: float | None = None
    where_range: tuple[float, float] | None = None


def parameter_box(
    low: ArrayLike, high: ArrayLike, names: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """A family's box ``(low, high)`` as float arrays of shape (d,), or raise ``ValueError``."""
    lo, hi = np.asarray(low, dtype=float).reshape(-1), np.asarray(high, dtype=float).reshape(-1)
    if lo.shape != (len(names),) or hi.shape != (len(names),):
        raise ValueError(f"bounds need one (low, high) pair per parameter {names}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ValueError(f"bounds need finite low < high, got {lo.tolist()}..{hi.tolist()}")
    return lo, hi


def check_threshold_bounds(bounds: tuple[float, float]) -> tuple[float, float]:
    """Return threshold bounds as floats, or raise unless ``0 < low < high <= 1``."""
    lo, hi = float(bounds[0]), float(bounds[1])
    if not 0 < lo < hi <= 1:
        raise ValueError(f"threshold bounds must satisfy 0 < low < high <= 1, got {bounds}")
    return lo, hi


class PolicyFamily(ABC):
    """A parameterised set of decision makers: ``theta -> DecisionMaker``.

    Subclass this and implement :meth:`policy` to add a family; set
    :attr:`names`, :attr:`units` and :attr:`bounds` (in ``__init__`` or as
    class attributes). Declare a capability only if it holds: a task's fast
    path must give the generic loop's results, and a parity test checks it.

    Attributes
    ----------
    names : tuple of str
        Parameter names, in ``theta`` order.
    units : tuple of str
        Unit of each parameter ("probability", "mm", "deg"...).
    bounds : (ndarray, ndarray)
        The box the search explores, each of shape (d,).
    threshold_index : int or None
        Index of a parameter that is the threshold of a
        :class:`~activetouch.policies.ThresholdPolicy` whose moves do not
        depend on it; ``None`` if there is none.
    fast_path : type of DecisionMaker or None
        The class every policy of the family is, exactly, with the
        parameters :meth:`engine_parameters` gives: a task whose vectorised
        engine runs that class runs the family on it
        (:class:`~activetouch.policies.ActiveFocal` moving in whole cells on
        the focal perception tasks, the contour follower on the contour
        task); ``None``: the generic loop.

    Examples
    --------
    >>> family = ActiveFocalFamily((0.01, 0.999), (-40.0, 0.0))
    >>> family.names, family.units
    (('threshold', 'focal_point'), ('probability', 'mm'))
    >>> family.policy([0.9, -20.0], PolicyContext(max_steps=50)).focal_point
    -20.0
    """

    names: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    bounds: tuple[np.ndarray, np.ndarray]
    threshold_index: int | None = None
    fast_path: type[DecisionMaker] | None = None

    @property
    def dimension(self) -> int:
        """Number of parameters."""
        return len(self.names)

    @abstractmethod
    def policy(self, theta: np.ndarray, context: PolicyContext) -> DecisionMaker:
        """The decision maker of parameters ``theta`` (shape (d,), inside :attr:`bounds`)."""

    def engine_parameters(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The :attr:`fast_path` policy's parameters for every row of ``thetas``, for its engine.

        ``(thresholds, focal points)`` for ActiveFocal, ``(thresholds,
        offsets)`` for the contour follower; only families with a
        :attr:`fast_path` implement it.
        """
        raise NotImplementedError(f"{type(self).__name__} declares no fast path")

    def config(self) -> dict:
        """The family's identity: its class, parameters and box."""
        lo, hi = self.bounds
        return {
            "family": type(self).__name__,
            "names": list(self.names),
            "units": list(self.units),
            "bounds": [lo.tolist(), hi.tolist()],
        }

    def __repr__(self) -> str:
        lo, hi = self.bounds
        return f"{type(self).__name__}(bounds={lo.tolist()}..{hi.tolist()})"


class ActiveFocalFamily(PolicyFamily):
    """:class:`~activetouch.policies.ActiveFocal` of ``theta = (threshold, focal point mm)``.

    Parameters
    ----------
    threshold_bounds : (float, float)
        Inside (0, 1].
    focal_bounds : (float, float)
        Range of focal points, task units (mm).
    """

    names = ("threshold", "focal_point")
    units = ("probability", "mm")
    threshold_index = 0
    fast_path = ActiveFocal

    def __init__(
        self, threshold_bounds: tuple[float, float], focal_bounds: tuple[float, float]
    ) -> None:
        t = check_threshold_bounds(threshold_bounds)
        self.bounds = parameter_box([t[0], focal_bounds[0]], [t[1], focal_bounds[1]], self.names)

    def policy(self, theta: np.ndarray, context: PolicyContext) -> ActiveFocal:
        t = np.asarray(theta, dtype=float).reshape(-1)
        return ActiveFocal(
            t[0], t[1], context.where, context.what, context.max_steps, context.resolution
        )

    def engine_parameters(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_2d(np.asarray(thetas, dtype=float))
        return t[:, 0], t[:, 1]


class PassiveStationaryFamily(PolicyFamily):
    """:class:`~activetouch.policies.PassiveStationary` of ``theta = (threshold,)``."""

    names = ("threshold",)
    units = ("probability",)
    threshold_index = 0

    def __init__(self, threshold_bounds: tuple[float, float]) -> None:
        t = check_threshold_bounds(threshold_bounds)
        self.bounds = parameter_box([t[0]], [t[1]], self.names)

    def policy(self, theta: np.ndarray, context: PolicyContext) -> PassiveStationary:
        t = np.asarray(theta, dtype=float).reshape(-1)
        return PassiveStationary(
            check_threshold(t[0]), context.where, context.what, context.max_steps
        )


class PassiveRandomFamily(PolicyFamily):
    """:class:`~activetouch.policies.PassiveRandom` of ``theta = (threshold,)``.

    Parameters
    ----------
    threshold_bounds : (float, float)
        Inside (0, 1].
    low, high : float, optional
        Range of the random targets, task units; the task's ``where_range``
        when omitted.
    """

    names = ("threshold",)
    units = ("probability",)
    threshold_index = 0

    def __init__(
        self,
        threshold_bounds: tuple[float, float],
        low: float | None = None,
        high: float | None = None,
    ) -> None:
        t = check_threshold_bounds(threshold_bounds)
        self.bounds = parameter_box([t[0]], [t[1]], self.names)
        self.low, self.high = low, high

    def policy(self, theta: np.ndarray, context: PolicyContext) -> PassiveRandom:
        t = np.asarray(theta, dtype=float).reshape(-1)
        low, high = self.low, self.high
        if low is None or high is None:
            if context.where_range is None:
                raise ValueError("PassiveRandomFamily needs low and high or a task's where_range")
            low, high = context.where_range
        return PassiveRandom(
            t[0], low, high, context.where, context.what, context.max_steps, context.resolution
        )
