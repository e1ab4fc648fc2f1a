"""Decision makers: the parameterised policies of dissertation sections 2.4 and 4.

- :class:`DecisionMaker`: the ABC (``reset(rng)``, ``decide(state) -> Action``).
- :class:`ThresholdPolicy`: the threshold decision rule shared by the BRL policies.
- :class:`ActiveFocal`, :class:`PassiveRandom`, :class:`PassiveStationary`.
- :class:`ContourFollower`: prediction offset and active correction (section 3.5).
- :class:`PolicyFamily`: ``theta -> DecisionMaker`` with names, bounds, units and
  declared capabilities; :class:`ActiveFocalFamily`, :class:`PassiveRandomFamily`,
  :class:`PassiveStationaryFamily`, :class:`ContourFamily`.
"""

from activetouch.actions import Action, Decision, Move
from activetouch.policies.base import DecisionMaker, ThresholdPolicy, check_threshold
from activetouch.policies.contour import ContourFamily, ContourFollower
from activetouch.policies.family import (
    ActiveFocalFamily,
    PassiveRandomFamily,
    PassiveStationaryFamily,
    PolicyContext,
    PolicyFamily,
)
from activetouch.policies.focal import ActiveFocal
from activetouch.policies.passive import PassiveRandom, PassiveStationary

__all__ = [
    "Action",
    "ActiveFocal",
    "ActiveFocalFamily",
    "ContourFamily",
    "ContourFollower",
    "Decision",
    "DecisionMaker",
    "Move",
    "PassiveRandom",
    "PassiveRandomFamily",
    "PassiveStationary",
    "PassiveStationaryFamily",
    "PolicyContext",
    "PolicyFamily",
    "ThresholdPolicy",
    "check_threshold",
]
