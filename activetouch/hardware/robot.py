"""The robot contract: poses in a work frame, linear moves, speeds, and the safety limits."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.errors import ActiveTouchError

AXES = ("x", "y", "z", "rx", "ry", "rz")


class UnsafeMoveError(ActiveTouchError, ValueError):
    """A move or speed was refused before anything was sent to the robot."""


def as_pose(pose: ArrayLike) -> np.ndarray:
    """Return ``pose`` as a float array ``(x, y, z, rx, ry, rz)`` (mm, degrees), or raise.

    A 3-vector is taken as a position with zero rotation. A NaN or infinite
    value raises :class:`UnsafeMoveError` (no such pose can be checked).
    """
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.size == 3:
        p = np.concatenate([p, np.zeros(3)])
    if p.size != 6:
        raise ValueError(f"a pose has 6 values (x, y, z mm, rx, ry, rz deg); got {p.size}")
    if not np.all(np.isfinite(p)):
        raise UnsafeMoveError(f"pose must be finite, got {p.tolist()}")
    return p


@dataclass(frozen=True)
class KeepOutCylinder:
    """A vertical cylinder in the work frame that the tool centre point must never enter.

    Parameters
    ----------
    centre : (float, float)
        Axis position (x, y), mm.
    radius : float
        Radius, mm.
    z_min, z_max : float
        Height range of the cylinder, mm.
    """

    centre: tuple[float, float]
    radius: float
    z_min: float = -np.inf
    z_max: float = np.inf

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"keep-out radius must be > 0, got {self.radius}")
        if not self.z_min < self.z_max:
            raise ValueError("keep-out cylinder needs z_min < z_max")

    def path_distance(self, start: np.ndarray, end: np.ndarray) -> float:
        """Smallest horizontal distance to the axis along the segment's part inside z range."""
        z0, z1 = start[2], end[2]
        if z0 == z1:
            if not self.z_min <= z0 <= self.z_max:
                return np.inf
            t_lo, t_hi = 0.0, 1.0
        else:
            ta, tb = (self.z_min - z0) / (z1 - z0), (self.z_max - z0) / (z1 - z0)
            t_lo, t_hi = max(0.0, min(ta, tb)), min(1.0, max(ta, tb))
            if t_lo > t_hi:
                return np.inf
        c = np.asarray(self.centre, dtype=float)
        a, d = start[:2] - c, end[:2] - start[:2]
        dd = float(d @ d)
        t = t_lo if dd == 0 else float(np.clip(-(a @ d) / dd, t_lo, t_hi))
        return float(np.linalg.norm(a + t * d))


@dataclass(frozen=True)
class WorkspaceLimits:
    """Where and how fast the tool may move, in the work frame.

    Every :class:`Robot` checks these before a move or speed change leaves
    the process; a violation raises :class:`UnsafeMoveError` naming the limit.

    Parameters
    ----------
    low, high : array_like, shape (3,)
        Box bounds on the tool position (x, y, z), mm.
    max_linear_speed : float
        Highest allowed linear speed, mm/s.
    max_angular_speed : float
        Highest allowed angular speed, deg/s.
    angle_low, angle_high : array_like, shape (3,), optional
        Bounds on (rx, ry, rz), degrees; unbounded when omitted.
    keep_out : KeepOutCylinder, optional
        A region no straight-line path may cross.

    Examples
    --------
    >>> limits = WorkspaceLimits([-50, -50, -10], [50, 50, 100], 50.0, 30.0)
    >>> limits.check_pose([0, 0, 120, 0, 0, 0])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    activetouch.hardware.robot.UnsafeMoveError: target z = 120 mm is above ... z <= 100 mm
    """

    low: Any
    high: Any
    max_linear_speed: float
    max_angular_speed: float
    angle_low: Any = None
    angle_high: Any = None
    keep_out: KeepOutCylinder | None = field(default=None)

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=float).reshape(-1)
        high = np.asarray(self.high, dtype=float).reshape(-1)
        if low.shape != (3,) or high.shape != (3,):
            raise ValueError("workspace low and high must be (x, y, z) triples in mm")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("workspace bounds must be finite")
        if np.any(low >= high):
            raise ValueError(f"workspace needs low < high on every axis, got {low} and {high}")
        a_lo = np.full(3, -np.inf) if self.angle_low is None else np.asarray(self.angle_low, float)
        a_hi = np.full(3, np.inf) if self.angle_high is None else np.asarray(self.angle_high, float)
        if a_lo.shape != (3,) or a_hi.shape != (3,) or np.any(a_lo >= a_hi):
            raise ValueError("angle bounds must be (rx, ry, rz) triples with low < high")
        for name in ("max_linear_speed", "max_angular_speed"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "angle_low", a_lo)
        object.__setattr__(self, "angle_high", a_hi)

    def check_pose(self, pose: ArrayLike) -> np.ndarray:
        """Return the pose as an array if it is inside the limits, else raise."""
        p = as_pose(pose)
        lo = np.concatenate([self.low, self.angle_low])
        hi = np.concatenate([self.high, self.angle_high])
        for i, name in enumerate(AXES):
            unit = "mm" if i < 3 else "deg"
            if p[i] < lo[i]:
                raise UnsafeMoveError(
                    f"target {name} = {p[i]:g} {unit} is below the workspace limit "
                    f"{name} >= {lo[i]:g} {unit}"
                )
            if p[i] > hi[i]:
                raise UnsafeMoveError(
                    f"target {name} = {p[i]:g} {unit} is above the workspace limit "
                    f"{name} <= {hi[i]:g} {unit}"
                )
        return p

    def check_move(self, start: ArrayLike | None, target: ArrayLike) -> np.ndarray:
        """Check a straight-line move from ``start`` (if known) to ``target``; return the target."""
        p = self.check_pose(target)
        if self.keep_out is not None:
            s = p if start is None else as_pose(start)
            if self.keep_out.path_distance(s, p) < self.keep_out.radius:
                raise UnsafeMoveError(
                    f"the path to {p[:3].tolist()} mm enters the keep-out cylinder at "
                    f"{list(self.keep_out.centre)} mm, radius {self.keep_out.radius:g} mm"
                )
        return p

    def check_speed(self, linear: float, angular: float) -> tuple[float, float]:
        """Return the speeds if they are positive and within the limits, else raise."""
        linear, angular = float(linear), float(angular)
        if not (np.isfinite(linear) and linear > 0 and np.isfinite(angular) and angular > 0):
            raise UnsafeMoveError(f"speeds must be positive, got {linear} mm/s, {angular} deg/s")
        if linear > self.max_linear_speed:
            raise UnsafeMoveError(
                f"linear speed {linear:g} mm/s exceeds the limit of {self.max_linear_speed:g} mm/s"
            )
        if angular > self.max_angular_speed:
            raise UnsafeMoveError(
                f"angular speed {angular:g} deg/s exceeds the limit of "
                f"{self.max_angular_speed:g} deg/s"
            )
        return linear, angular


class Robot(ABC):
    """An arm that moves a tool (the tactile sensor) in a work frame.

    Poses are ``(x, y, z, rx, ry, rz)`` in mm and degrees in the work frame.
    The public methods check :class:`WorkspaceLimits` and only then call the
    subclass hooks (:meth:`_move_linear`, :meth:`_set_speed`), so no
    subclass can send an unsafe move by forgetting a check.

    Parameters
    ----------
    limits : WorkspaceLimits
        Required: there is no unlimited robot.
    """

    def __init__(self, limits: WorkspaceLimits) -> None:
        if not isinstance(limits, WorkspaceLimits):
            raise TypeError("a Robot needs WorkspaceLimits; limits are not optional")
        self.limits = limits
        self._last_target: np.ndarray | None = None
        self._speed = self.default_speed

    @property
    def default_speed(self) -> tuple[float, float]:
        """The speed a new connection starts at: the lower of 20 and the limits (mm/s, deg/s)."""
        return (min(20.0, self.limits.max_linear_speed), min(20.0, self.limits.max_angular_speed))

    @property
    def pose(self) -> np.ndarray:
        """The current tool pose, shape (6,), mm and degrees."""
        return as_pose(self._read_pose())

    def move_linear(self, pose: ArrayLike) -> None:
        """Move the tool in a straight line to ``pose`` (blocking), after the safety checks.

        The target is checked against the box and angle bounds before the
        current pose is read (for the keep-out path check), so a target
        outside the limits is refused without a byte sent.
        """
        target = self.limits.check_pose(pose)
        start = self._last_target if self._last_target is not None else self.pose
        target = self.limits.check_move(start, target)
        self._move_linear(target)
        self._last_target = target

    @property
    def linear_speed(self) -> float:
        """Commanded linear speed, mm/s."""
        return self._speed[0]

    @property
    def angular_speed(self) -> float:
        """Commanded angular speed, deg/s."""
        return self._speed[1]

    def set_speed(self, linear: float, angular: float) -> None:
        """Set the linear (mm/s) and angular (deg/s) speeds, after the safety checks."""
        speed = self.limits.check_speed(linear, angular)
        self._set_speed(*speed)
        self._speed = speed

    def close(self) -> None:  # noqa: B027
        """Release the connection (no-op by default)."""

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @abstractmethod
    def _read_pose(self) -> ArrayLike:
        """Read the pose from the robot."""

    @abstractmethod
    def _move_linear(self, pose: np.ndarray) -> None:
        """Send a checked straight-line move and wait for it to finish."""

    @abstractmethod
    def _set_speed(self, linear: float, angular: float) -> None:
        """Send checked speeds."""
