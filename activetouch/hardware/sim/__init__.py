"""Simulated hardware: object scenes, a TacTip model and its camera frames, a robot.

Nobody using the library needs a robot lab to run the dissertation's
experiments: these stand in for the rig behind the same interfaces.
:class:`SimulatedAbbController` is a loopback TCP server speaking the ABB
RAPID server's protocol, and :class:`SimulatedCamera` films the simulated
tip at the controller's live pose, so the real hardware adapters run end
to end without a rig.
"""

from typing import TYPE_CHECKING

from activetouch.hardware.sim.robot import SimulatedRobot
from activetouch.hardware.sim.scene import Cylinder, Disk, FlatSurface, Scene, Surface
from activetouch.hardware.sim.tactip import SimulatedTacTip, TacTipGeometry, press_profile
from activetouch.lazy_import import lazy_attributes

if TYPE_CHECKING:
    from activetouch.hardware.sim.abb_controller import Fault, SimulatedAbbController
    from activetouch.hardware.sim.camera import SimulatedCamera
    from activetouch.hardware.sim.render import render_frame, render_tap

# The controller needs sockets and threads, the camera and renderer OpenCV; simulated taps
# and the tasks never need them, so they are imported on first use.
_LAZY = {
    "Fault": "abb_controller",
    "SimulatedAbbController": "abb_controller",
    "SimulatedCamera": "camera",
    "render_frame": "render",
    "render_tap": "render",
}


__getattr__ = lazy_attributes(__name__, _LAZY)


__all__ = [
    "Cylinder",
    "Disk",
    "Fault",
    "FlatSurface",
    "Scene",
    "SimulatedAbbController",
    "SimulatedCamera",
    "SimulatedRobot",
    "SimulatedTacTip",
    "Surface",
    "TacTipGeometry",
    "press_profile",
    "render_frame",
    "render_tap",
]
