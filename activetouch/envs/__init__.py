"""Gymnasium environments over the tasks (the ``gym`` extra: ``pip install activetouch[gym]``).

- :class:`PerceptionEnv`: curvature, orientation or the real edge; the agent state (or the
  raw taps) in, decide or move along "where" out, the task's Bayes risk as
  reward.
- :class:`ContourEnv`: the correction steps of the contour-following task.
- :class:`PerceptionVectorEnv`: many perception episodes in lockstep on the
  replayed taps (Gymnasium's vector API).
- :class:`MoveSet`: the discrete actions; :class:`FocalTaskView` and
  :class:`ContourTaskView`: what the environments read from a task.

Importing this package registers ``activetouch/Curvature-v0``,
``activetouch/Orientation-v0``, ``activetouch/Contour-v0`` and
``activetouch/Edge-v0`` (the real TacTip's edge task, whose data are read
on ``gymnasium.make``; see :data:`~activetouch.envs.registration.ENV_IDS`)
for ``gymnasium.make``.
"""

try:
    import gymnasium  # noqa: F401
except ImportError as exc:  # pragma: no cover - depends on the install
    raise ImportError("activetouch.envs needs gymnasium: pip install 'activetouch[gym]'") from exc

from activetouch.envs.actions import DECIDE, MoveSet
from activetouch.envs.adapter import ContourTaskView, FocalTaskView
from activetouch.envs.contour import ContourEnv
from activetouch.envs.perception import PerceptionEnv, state_space
from activetouch.envs.registration import ENV_IDS, register
from activetouch.envs.render import belief_image
from activetouch.envs.vector import PerceptionVectorEnv

register()

__all__ = [
    "DECIDE",
    "ENV_IDS",
    "ContourEnv",
    "ContourTaskView",
    "FocalTaskView",
    "MoveSet",
    "PerceptionEnv",
    "PerceptionVectorEnv",
    "belief_image",
    "register",
    "state_space",
]
