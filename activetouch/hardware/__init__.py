"""Robots and tactile sensors, real and simulated, behind two small contracts.

- :class:`Robot` (poses in mm/deg in a work frame, limit-checked linear moves)
  with :class:`WorkspaceLimits`, :class:`KeepOutCylinder`, :class:`UnsafeMoveError`.
- :class:`TactileSensor`: ``tap(robot, pose, depth) -> (frames, pins, 2)`` pixels.
- :mod:`activetouch.hardware.sim`: simulated TacTip, camera frames and robot.
- :class:`AbbRobot`: the ABB arm over its RAPID socket server (:mod:`~activetouch.hardware.abb`),
  with :class:`JointLimits` and its errors.
- :class:`TacTipCamera`: the real TacTip over OpenCV, with :class:`FrameProcessor`,
  :class:`PinDetector` and :class:`PinTracker`.
- :mod:`~activetouch.hardware.rig` (the rig file, :class:`~activetouch.hardware.rig.RigConfig`),
  :mod:`~activetouch.hardware.rig_session` (:class:`~activetouch.hardware.rig_session.Rig`, a
  session that starts and ends at the safe pose) and
  :mod:`~activetouch.hardware.collect_checkpoint` (resumable collection).
"""

from typing import TYPE_CHECKING

from activetouch.hardware.robot import (
    KeepOutCylinder,
    Robot,
    UnsafeMoveError,
    WorkspaceLimits,
    as_pose,
)
from activetouch.hardware.sensor import TactileSensor, pressed_pose
from activetouch.lazy_import import lazy_attributes

if TYPE_CHECKING:
    from activetouch.hardware.abb import (
        AbbRobot,
        JointLimits,
        RobotCommandError,
        RobotConnectionError,
        RobotProtocolError,
    )
    from activetouch.hardware.frame_processing import FrameProcessor
    from activetouch.hardware.pin_detection import PinDetector
    from activetouch.hardware.pin_tracking import PinTracker
    from activetouch.hardware.tactip import CameraError, TacTipCamera, TapCapture

# The adapters pull in OpenCV and scipy.spatial; simulated work and the tasks never need
# them, so they are imported on first use.
_LAZY = {
    "AbbRobot": "abb",
    "JointLimits": "abb",
    "RobotCommandError": "abb",
    "RobotConnectionError": "abb",
    "RobotProtocolError": "abb",
    "FrameProcessor": "frame_processing",
    "PinDetector": "pin_detection",
    "PinTracker": "pin_tracking",
    "CameraError": "tactip",
    "TacTipCamera": "tactip",
    "TapCapture": "tactip",
}


__getattr__ = lazy_attributes(__name__, _LAZY)


__all__ = [
    "AbbRobot",
    "CameraError",
    "FrameProcessor",
    "JointLimits",
    "KeepOutCylinder",
    "PinDetector",
    "PinTracker",
    "Robot",
    "RobotCommandError",
    "RobotConnectionError",
    "RobotProtocolError",
    "TacTipCamera",
    "TactileSensor",
    "TapCapture",
    "UnsafeMoveError",
    "WorkspaceLimits",
    "as_pose",
    "pressed_pose",
]
