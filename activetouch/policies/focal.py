"""The active focal policy (dissertation sections 2.4 and 4.1)."""

from __future__ import annotations

import math

from activetouch.beliefs import AgentState
from activetouch.policies.base import ThresholdPolicy


class ActiveFocal(ThresholdPolicy):
    """After every tap, move from the estimated position to a focal point.

    Parameters
    ----------
    threshold : float
        Decision threshold probability, in (0, 1].
    focal_point : float
        Target position of the "where" variable, in task units (mm).
    where, what, max_steps, resolution
        See :class:`ThresholdPolicy`.

    Examples
    --------
    >>> from activetouch.beliefs import AgentState
    >>> p = ActiveFocal(threshold=0.9, focal_point=-20.0)
    >>> p.decide(AgentState({"position": -27.0, "object": 1}, {"position": 0.3, "object": 0.5}, 1))
    Move(delta=mappingproxy({'position': 7.0}))
    """

    def __init__(
        self,
        threshold: float,
        focal_point: float,
        where: str = "position",
        what: str = "object",
        max_steps: int | None = None,
        resolution: float | None = None,
    ) -> None:
        super().__init__(threshold, where, what, max_steps, resolution)
        self.focal_point = float(focal_point)
        if not math.isfinite(self.focal_point):
            raise ValueError(f"focal point must be finite, got {focal_point}")

    def move(self, state: AgentState) -> float:
        return self.focal_point - state.estimate[self.where]
