"""The rig benches of the curvature and orientation tasks, and their rig-file sections.

A bench says where a task's objects are on a rig; its schema
(:func:`read_curvature_bench`, :func:`read_orientation_bench`) reads and
checks the rig file section of the same name. The task definitions hand
these schemas to :class:`~activetouch.hardware.rig.RigConfig`, which knows
no task.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.collect import Protocol
from activetouch.hardware.rig_section import (
    POSE,
    RigSection,
    parse_number,
    parse_poses,
    parse_positive,
    parse_vector,
)
from activetouch.hardware.robot import as_pose
from activetouch.hardware.sim.scene import Cylinder, Disk, Scene, Surface
from activetouch.tasks.protocols import (
    CURVATURE_AXIS,
    curvature_pose,
    curvature_protocol,
    orientation_pose,
    orientation_protocol,
)


def _tap_depths(depth: float, clearance: float) -> tuple[float, float]:
    depth, clearance = float(depth), float(clearance)
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be a positive number of mm, got {depth}")
    if not (np.isfinite(clearance) and clearance > 0):
        raise ValueError(f"clearance must be a positive number of mm, got {clearance}")
    return depth, clearance


def _values(values: ArrayLike | None, name: str) -> np.ndarray | None:
    if values is None:
        return None
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty list of finite numbers")
    return v


@dataclass(frozen=True)
class CurvatureBench:
    """Cylinders lying along the work frame's y axis, tapped across their axes (section 4.1.1).

    Parameters
    ----------
    axis_poses : sequence of array_like, shape (6,)
        Per cylinder (object id 0, 1, ...), the pose that touches the top of
        the cylinder over its axis, work frame, mm and degrees.
    diameters : sequence of float, optional
        The cylinders' diameters, mm: recorded in the metadata, and needed to
        film the bench with the simulated camera (:meth:`scene`).
    depth : float
        Press depth of a tap, mm.
    clearance : float
        Height above a tap pose from which the tip approaches, mm.

    Examples
    --------
    >>> bench = CurvatureBench([[0, 0, 0, 0, 0, 0], [150, 0, 0, 0, 0, 0]], diameters=[30, 40])
    >>> bench.pose(1, -25.0)[:3].tolist()  # 5 mm before the second axis
    [145.0, 0.0, 0.0]
    >>> len(bench.protocol(positions=[-21.0, -20.0, -19.0]))
    6
    """

    axis_poses: tuple
    diameters: tuple | None = None
    depth: float = 5.0
    clearance: float = 5.0

    task = "curvature"
    where = "position"
    what = "object"

    def __post_init__(self) -> None:
        poses = tuple(as_pose(p).copy() for p in self.axis_poses)
        if not poses:
            raise ValueError("a curvature bench needs at least one cylinder axis pose")
        diameters = _values(self.diameters, "diameters")
        if diameters is not None and (diameters.size != len(poses) or np.any(diameters <= 0)):
            raise ValueError(
                f"diameters needs one positive diameter (mm) per axis pose ({len(poses)})"
            )
        depth, clearance = _tap_depths(self.depth, self.clearance)
        object.__setattr__(self, "axis_poses", poses)
        object.__setattr__(
            self, "diameters", None if diameters is None else tuple(diameters.tolist())
        )
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "clearance", clearance)

    @property
    def classes(self) -> np.ndarray:
        """The object ids, ``0 .. cylinders - 1``."""
        return np.arange(len(self.axis_poses), dtype=float)

    def pose(self, what: float, where: float) -> np.ndarray:
        """The tap pose on object ``what`` at ``position`` ``where`` mm (axis at -20 mm)."""
        k = int(what)
        if k != what or not 0 <= k < len(self.axis_poses):
            raise ValueError(
                f"object {what} is not one of the bench's ids 0..{len(self.axis_poses) - 1}"
            )
        return curvature_pose(self.axis_poses[k], float(where) - CURVATURE_AXIS)

    def protocol(
        self, positions: ArrayLike | None = None, classes: ArrayLike | None = None
    ) -> Protocol:
        """The collection protocol, optionally at chosen positions (mm) and object ids only."""
        pos = _values(positions, "positions")
        protocol = curvature_protocol(
            self.axis_poses,
            None if pos is None else np.round(pos - CURVATURE_AXIS, 10),
            self.depth,
            self.clearance,
        )
        if classes is None:
            return protocol
        wanted = _values(classes, "classes")
        unknown = sorted(set(wanted.tolist()) - set(self.classes.tolist()))
        if unknown:
            raise ValueError(
                f"objects {unknown} are not on the bench (ids 0..{len(self.axis_poses) - 1})"
            )
        return protocol.subset(np.isin(protocol.labels()[self.what], wanted))

    def scene(self) -> Surface:
        """The cylinders as a simulated scene (needs :attr:`diameters`)."""
        if self.diameters is None:
            raise ValueError(
                "the simulated camera needs the cylinders' diameters (curvature.diameters)"
            )
        return Scene(
            [
                Cylinder(d / 2, axis_x=p[0], top=p[2])
                for d, p in zip(self.diameters, self.axis_poses, strict=True)
            ]
        )

    def to_dict(self) -> dict:
        """Plain-JSON form (the rig file's ``curvature`` section)."""
        return {
            "axis_poses": [p.tolist() for p in self.axis_poses],
            "diameters": None if self.diameters is None else list(self.diameters),
            "depth": self.depth,
            "clearance": self.clearance,
        }


@dataclass(frozen=True)
class OrientationBench:
    """A disk whose edge is tapped across with the sensor turned on the spot (section 4.2.1).

    Parameters
    ----------
    edge_pose : array_like, shape (6,)
        The pose touching the edge point, work frame, mm (its rotation is ignored).
    normal : float
        Direction of the disk's outward normal at that point in the work frame, degrees.
    radius : float, optional
        The disk's radius, mm: needed to film it with the simulated camera.
    depth, clearance : float
        Press depth and approach clearance of a tap, mm.

    Examples
    --------
    >>> bench = OrientationBench([54, 0, 0, 0, 0, 0], radius=54.0)
    >>> bench.pose(90.0, 10.0).tolist()  # on the edge, tangent along the sensor's y
    [54.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    edge_pose: np.ndarray
    normal: float = 0.0
    radius: float | None = None
    depth: float = 5.0
    clearance: float = 5.0

    task = "orientation"
    where = "position"
    what = "angle"

    def __post_init__(self) -> None:
        if not np.isfinite(self.normal):
            raise ValueError(f"normal must be a finite angle in degrees, got {self.normal}")
        if self.radius is not None and not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be a positive number of mm, got {self.radius}")
        depth, clearance = _tap_depths(self.depth, self.clearance)
        object.__setattr__(self, "edge_pose", as_pose(self.edge_pose).copy())
        object.__setattr__(self, "normal", float(self.normal))
        object.__setattr__(self, "radius", None if self.radius is None else float(self.radius))
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "clearance", clearance)

    def pose(self, what: float, where: float) -> np.ndarray:
        """The tap pose at tangent angle ``what`` degrees and radial position ``where`` mm."""
        return orientation_pose(self.edge_pose, float(what), float(where), self.normal)

    def protocol(
        self, positions: ArrayLike | None = None, classes: ArrayLike | None = None
    ) -> Protocol:
        """The collection protocol, optionally at chosen positions (mm) and angles (degrees)."""
        return orientation_protocol(
            self.edge_pose,
            _values(classes, "classes"),
            _values(positions, "positions"),
            self.normal,
            self.depth,
            self.clearance,
        )

    def scene(self) -> Surface:
        """The disk as a simulated scene (needs :attr:`radius`)."""
        if self.radius is None:
            raise ValueError("the simulated camera needs the disk's radius (orientation.radius)")
        n = np.radians(self.normal)
        centre = self.edge_pose[:2] - self.radius * np.array([np.cos(n), np.sin(n)])
        return Disk(self.radius, centre=centre, top=self.edge_pose[2])

    def to_dict(self) -> dict:
        """Plain-JSON form (the rig file's ``orientation`` section)."""
        return {
            "edge_pose": self.edge_pose.tolist(),
            "normal": self.normal,
            "radius": self.radius,
            "depth": self.depth,
            "clearance": self.clearance,
        }


def read_curvature_bench(s: RigSection) -> CurvatureBench:
    """The curvature bench of a rig file section (its fields: ``docs/hardware.md``)."""
    poses = s.get("axis_poses", parse_poses, f"a list of {POSE}, one per cylinder")
    diameters = s.get(
        "diameters", lambda v: tuple(parse_positive(x) for x in v), "diameters, mm", None
    )
    depth = s.get("depth", parse_positive, "a press depth, mm > 0", 5.0)
    clearance = s.get("clearance", parse_positive, "an approach height, mm > 0", 5.0)
    s.done()
    try:
        return CurvatureBench(poses, diameters, depth, clearance)
    except ValueError as exc:
        s.fail(str(exc))


def read_orientation_bench(s: RigSection) -> OrientationBench:
    """The orientation bench of a rig file section (its fields: ``docs/hardware.md``)."""
    edge = s.get("edge_pose", parse_vector(6), f"{POSE} touching the edge")
    normal = s.get("normal", parse_number, "the outward normal's direction, degrees", 0.0)
    radius = s.get("radius", parse_positive, "the disk's radius, mm", None)
    depth = s.get("depth", parse_positive, "a press depth, mm > 0", 5.0)
    clearance = s.get("clearance", parse_positive, "an approach height, mm > 0", 5.0)
    s.done()
    try:
        return OrientationBench(edge, normal, radius, depth, clearance)
    except ValueError as exc:
        s.fail(str(exc))
