"""Contour following as a decision maker: prediction offset and active correction (3.5, 4.3).

The algorithm of dissertation Table 4.1. Each iteration makes a passive
prediction step of ``step`` mm along the estimated edge tangent turned by
``offset`` degrees (positive turns towards the object), then active
correction steps along the normal to the prediction direction, each from
the estimated radial position to the focal point, until the posterior of
the MAP tangent angle reaches the threshold. The belief starts afresh for
every correction sequence (a prediction move has ``restart``) and shifts
along the radial axis with every correction move. An episode is an initial
correction sequence plus ``iterations`` iterations.
"""

from __future__ import annotations

import numpy as np

from activetouch.actions import Action, Decision, Move
from activetouch.beliefs import AgentState
from activetouch.policies.base import DecisionMaker, check_threshold
from activetouch.policies.family import (
    PolicyContext,
    PolicyFamily,
    check_threshold_bounds,
    parameter_box,
)


class ContourFollower(DecisionMaker):
    """Follow an edge in the plane: predict along the tangent, correct towards the focal point.

    Moves name the Cartesian sensor displacement ``x``, ``y`` (mm, work
    frame) and, for corrections, the radial displacement along the "where"
    variable that the estimator predicts.

    Parameters
    ----------
    threshold : float
        Decision threshold on the MAP tangent angle's posterior, in (0, 1].
    offset : float
        Turn of the prediction direction from the estimated tangent, degrees.
    focal_point : float
        Radial position the corrections aim at, task units (mm; the edge).
    step : float
        Prediction step length, mm.
    iterations : int
        Prediction/correction iterations after the initial correction sequence.
    max_corrections : int
        Taps after which a correction sequence ends regardless.
    where, angle : str
        Names of the radial position and tangent angle variables.

    Examples
    --------
    >>> p = ContourFollower(0.9, 0.0, focal_point=10.0, step=5.0, iterations=1)
    >>> p.reset()
    >>> s = AgentState({"position": 8.0, "angle": 90.0}, {"position": 0.5, "angle": 0.5}, 1)
    >>> p.decide(s).get("position")
    2.0
    """

    def __init__(
        self,
        threshold: float,
        offset: float,
        focal_point: float,
        step: float = 5.0,
        iterations: int = 50,
        max_corrections: int = 20,
        where: str = "position",
        angle: str = "angle",
    ) -> None:
        self.threshold = check_threshold(threshold)
        if not (np.isfinite(offset) and np.isfinite(focal_point)):
            raise ValueError(f"offset and focal point must be finite, got {offset}, {focal_point}")
        if int(iterations) < 0 or int(max_corrections) < 1 or not (np.isfinite(step) and step > 0):
            raise ValueError("need iterations >= 0, max_corrections >= 1 and step > 0")
        self.offset, self.focal_point, self.step = float(offset), float(focal_point), float(step)
        self.iterations, self.max_corrections = int(iterations), int(max_corrections)
        self.where, self.angle = where, angle
        self.reset()

    @property
    def max_taps(self) -> int:
        """The most taps an episode can take."""
        return (self.iterations + 1) * self.max_corrections

    def reset(self, rng: np.random.Generator | None = None) -> None:
        self._iteration = 0
        self._taps = 0  # taps of the current correction sequence
        self._normal = -np.pi / 2  # outward normal of the prediction direction, radians

    def decide(self, state: AgentState) -> Action:
        state.require(self.where, self.angle)
        self._taps += 1
        estimate = state.estimate
        if state.probability[self.angle] >= self.threshold or self._taps == self.max_corrections:
            if self._iteration == self.iterations:
                return Decision(dict(estimate))
            self._iteration += 1
            self._taps = 0
            direction = np.radians(estimate[self.angle] + self.offset)
            self._normal = direction - np.pi / 2
            return Move(
                {"x": self.step * np.cos(direction), "y": self.step * np.sin(direction)},
                restart=True,
            )
        if self._iteration == 0:
            self._normal = np.radians(estimate[self.angle]) - np.pi / 2
        delta = self.focal_point - estimate[self.where]
        return Move(
            {
                "x": delta * np.cos(self._normal),
                "y": delta * np.sin(self._normal),
                self.where: delta,
            }
        )


class ContourFamily(PolicyFamily):
    """:class:`ContourFollower` of ``theta = (threshold, offset deg)``.

    Parameters
    ----------
    threshold_bounds : (float, float)
        Inside (0, 1].
    offset_bounds : (float, float)
        Range of prediction offsets, degrees.
    focal_point : float
        Radial position of the edge the corrections aim at, mm.
    step, iterations, max_corrections
        See :class:`ContourFollower`.
    """

    names = ("threshold", "offset")
    units = ("probability", "deg")
    fast_path = ContourFollower

    def __init__(
        self,
        threshold_bounds: tuple[float, float],
        offset_bounds: tuple[float, float],
        focal_point: float,
        step: float = 5.0,
        iterations: int = 50,
        max_corrections: int = 20,
    ) -> None:
        t = check_threshold_bounds(threshold_bounds)
        self.bounds = parameter_box([t[0], offset_bounds[0]], [t[1], offset_bounds[1]], self.names)
        self.focal_point, self.step = float(focal_point), float(step)
        self.iterations, self.max_corrections = int(iterations), int(max_corrections)

    def policy(self, theta: np.ndarray, context: PolicyContext) -> ContourFollower:
        t = np.asarray(theta, dtype=float).reshape(-1)
        return ContourFollower(
            t[0],
            t[1],
            self.focal_point,
            self.step,
            self.iterations,
            self.max_corrections,
            context.where,
            context.what,
        )

    def engine_parameters(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(thresholds, offsets deg)`` of every row of ``thetas`` for the vectorised engine."""
        t = np.atleast_2d(np.asarray(thetas, dtype=float))
        return t[:, 0], t[:, 1]

    def config(self) -> dict:
        return {
            **super().config(),
            "focal_point": self.focal_point,
            "step": self.step,
            "iterations": self.iterations,
            "max_corrections": self.max_corrections,
        }
