"""Actions: what a decision maker hands back to the loop (dissertation section 3.1).

A decision maker produces either a :class:`Move` (a relative move of the
sensor, in task units, that the world executes and the estimator's motion
model predicts) or a :class:`Decision` (the final inference, which ends the
episode). Treating inferences as actions is the simplification of section 3.1.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType


def _frozen_floats(values: Mapping[str, float], what: str) -> Mapping[str, float]:
    out = {}
    for name, v in values.items():
        f = float(v)
        if not math.isfinite(f):
            raise ValueError(f"{what} for {name!r} must be finite, got {v}")
        out[str(name)] = f
    return MappingProxyType(out)


@dataclass(frozen=True)
class Action:
    """Base class of everything a decision maker can return."""


@dataclass(frozen=True)
class Move(Action):
    """A relative move of the sensor.

    Parameters
    ----------
    delta : mapping of str to float
        Displacement per state variable in task units (mm for positions,
        degrees for angles). Variables not named do not move.
    restart : bool
        The estimator starts again from its prior after this move instead
        of predicting it (a new sequence of observations, as after a contour
        follower's prediction step).

    Examples
    --------
    >>> Move({"position": 2.5}).delta["position"]
    2.5
    """

    delta: Mapping[str, float]
    restart: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "delta", _frozen_floats(self.delta, "move"))
        object.__setattr__(self, "restart", bool(self.restart))

    def __repr__(self) -> str:
        # restart shown only when set, so plain moves print as they always have
        return f"Move(delta={self.delta!r}" + (", restart=True)" if self.restart else ")")

    def get(self, name: str) -> float:
        """Displacement along ``name`` (0 when the move does not name it)."""
        return self.delta.get(name, 0.0)


@dataclass(frozen=True)
class Decision(Action):
    """The final inference of an episode.

    Parameters
    ----------
    estimate : mapping of str to float
        The reported value of each decided variable (class ids as floats).
    forced : bool
        True when the decision was forced by the step limit rather than
        reached by the threshold rule.
    """

    estimate: Mapping[str, float]
    forced: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "estimate", _frozen_floats(self.estimate, "decision"))
