"""The built-in simulated rig: the offline benches on a simulated ABB arm and TacTip camera."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from activetouch.tasks.datasets import (
    CYLINDER_DIAMETERS,
    DISK_RADIUS,
    curvature_scene,
    orientation_scene,
)

if TYPE_CHECKING:
    from activetouch.hardware.rig import RigConfig


def simulated_rig_description() -> dict[str, Any]:
    """The built-in simulated rig as the JSON a rig file would hold.

    The benches are those of the offline data (:func:`~activetouch.tasks.datasets.curvature_scene`,
    :func:`~activetouch.tasks.datasets.orientation_scene`): five cylinders
    150 mm apart with their tops at z = 0, and the 54 mm disk with its edge
    point at x = 54 mm. Work frame and TCP are the identity; the arm taps at
    20 mm/s and travels between objects at 20 mm above them.
    """
    _, axis_poses = curvature_scene()
    _, edge_pose = orientation_scene()
    return {
        "robot": {
            "limits": {
                "low": [-40.0, -40.0, -10.0],
                "high": [640.0, 40.0, 50.0],
                "angle_low": [-1.0, -1.0, -180.0],
                "angle_high": [1.0, 1.0, 180.0],
                "max_linear_speed": 100.0,
                "max_angular_speed": 90.0,
            },
            "work_frame": [0.0] * 6,
            "tcp": [0.0] * 6,
            "safe_pose": [0.0, 0.0, 40.0, 0.0, 0.0, 0.0],
            "travel_height": 20.0,
            "tap_speed": [20.0, 20.0],
            "travel_speed": [60.0, 90.0],
        },
        "camera": {"frames": 15},
        "curvature": {
            "axis_poses": [p.tolist() for p in axis_poses],
            "diameters": list(CYLINDER_DIAMETERS),
            "depth": 5.0,
            "clearance": 5.0,
        },
        "orientation": {
            "edge_pose": edge_pose.tolist(),
            "normal": 0.0,
            "radius": DISK_RADIUS,
            "depth": 5.0,
            "clearance": 5.0,
        },
    }


def simulated_rig() -> RigConfig:
    """The built-in simulated rig (:func:`simulated_rig_description`), checked like a rig file.

    Examples
    --------
    >>> rig = simulated_rig()
    >>> curvature, orientation = rig.bench("curvature"), rig.bench("orientation")
    >>> len(curvature.axis_poses), orientation.radius, rig.robot.safe_pose.tolist()
    (5, 54.0, [0.0, 0.0, 40.0, 0.0, 0.0, 0.0])
    """
    # the rig file's camera settings need OpenCV: imported when a rig is built, not with the task
    from activetouch.hardware.rig import RigConfig

    return RigConfig.from_dict(simulated_rig_description(), source="the built-in simulated rig")
