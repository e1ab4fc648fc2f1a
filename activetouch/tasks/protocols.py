"""The collection protocols of the curvature and orientation tasks (sections 4.1.1 and 4.2.1).

Each protocol is a :class:`~activetouch.hardware.collect.Protocol`: the tap
sites in the work frame and their labels, which
:func:`~activetouch.hardware.collect.collect` runs on any robot and sensor.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.collect import Protocol, TapSite
from activetouch.hardware.robot import as_pose

CURVATURE_AXIS = -20.0
"""The ``position`` label of the taps over a cylinder's axis, mm (the dissertation's frame)."""


def curvature_pose(axis_pose: ArrayLike, offset: float) -> np.ndarray:
    """The tap pose ``offset`` mm along the work frame's x from the pose over a cylinder's axis.

    The tap's ``position`` label is ``offset + CURVATURE_AXIS`` (section 4.1.1).

    Examples
    --------
    >>> curvature_pose([150, 0, 0, 0, 0, 0], -5.0).tolist()
    [145.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    pose = as_pose(axis_pose).copy()
    pose[0] += offset
    return pose


def orientation_pose(
    edge_pose: ArrayLike, angle: float, position: float, normal: float = 0.0
) -> np.ndarray:
    """The tap pose across a disk edge at radial ``position`` and tangent ``angle`` (4.2.1).

    The sensor is turned about z so that the edge's tangent, seen in the
    sensor frame, points along ``angle`` degrees (the tangent is the outward
    normal turned +90 degrees, so the disk lies to its left), and moved along
    the outward normal (at ``normal`` degrees in the work frame) so that
    ``position`` 10 mm is on the edge and smaller positions are over the disk.

    Examples
    --------
    >>> orientation_pose([54, 0, 0, 0, 0, 0], angle=0.0, position=12.0).tolist()
    [56.0, 0.0, 0.0, 0.0, 0.0, 90.0]
    """
    pose = as_pose(edge_pose).copy()
    n = np.radians(normal)
    pose[0] += (position - 10.0) * np.cos(n)
    pose[1] += (position - 10.0) * np.sin(n)
    pose[5] = (normal + 90.0 - angle + 180.0) % 360.0 - 180.0
    return pose


def curvature_protocol(
    axis_poses: Sequence[ArrayLike],
    offsets: ArrayLike | None = None,
    depth: float = 5.0,
    clearance: float = 5.0,
) -> Protocol:
    """Taps across cylinders, perpendicular to their axes (dissertation section 4.1.1).

    For each cylinder, taps along the work frame's x axis at ``offsets`` from
    the pose over its axis (400 taps at 0.1 mm across 40 mm by default). The
    ``position`` label follows the dissertation's frame: the tap range runs
    from -40 to 0 mm and the axis is at -20 mm.

    Parameters
    ----------
    axis_poses : sequence of array_like, shape (6,)
        Per cylinder, the pose touching the top of the cylinder over its axis.
    offsets : array_like, optional
        Offsets across the axis, mm; ``-20, -19.9, ..., 19.9`` by default.
    depth, clearance : float
        Press depth and approach clearance, mm.
    """
    off = np.round(np.arange(400) * 0.1 - 20.0, 10) if offsets is None else np.asarray(offsets)
    sites = []
    for k, axis_pose in enumerate(axis_poses):
        for o in off:
            pose = curvature_pose(axis_pose, o)
            sites.append(TapSite(pose, {"object": float(k), "position": float(o) + CURVATURE_AXIS}))
    return Protocol(
        "curvature",
        tuple(sites),
        depth,
        clearance,
        {"task": "curvature", "objects": len(axis_poses), "position_frame": "axis at -20 mm"},
    )


def orientation_protocol(
    edge_pose: ArrayLike,
    angles: ArrayLike | None = None,
    positions: ArrayLike | None = None,
    normal: float = 0.0,
    depth: float = 5.0,
    clearance: float = 5.0,
) -> Protocol:
    """Taps across a disk edge with the sensor rotated on the spot (section 4.2.1).

    For every edge angle class (36 at 10 degrees by default) the sensor is
    rotated so that the edge's tangent, seen in the sensor frame, points
    along ``angle`` (the tangent is the outward normal turned +90 degrees,
    so the disk lies to its left), then taps at ``positions`` along the
    outward normal (40 taps at 0.5 mm across 20 mm by default; the edge is at
    10 mm, smaller positions are over the disk).

    Parameters
    ----------
    edge_pose : array_like, shape (6,)
        The pose touching the edge point (its rotation is ignored).
    angles : array_like, optional
        Tangent angles in the sensor frame, degrees.
    positions : array_like, optional
        Radial positions, mm, edge at 10.
    normal : float
        Direction of the disk's outward normal at the edge point in the work
        frame, degrees.
    depth, clearance : float
        Press depth and approach clearance, mm.
    """
    ang = np.arange(0.0, 360.0, 10.0) if angles is None else np.asarray(angles, float)
    pos = np.arange(40) * 0.5 if positions is None else np.asarray(positions, float)
    sites = [
        TapSite(orientation_pose(edge_pose, a, r, normal), {"angle": a, "position": r})
        for a in ang.tolist()
        for r in pos.tolist()
    ]
    return Protocol(
        "orientation",
        tuple(sites),
        depth,
        clearance,
        {"task": "orientation", "edge_position": 10.0, "angle_convention": "tangent, disk on left"},
    )
