"""The rig description: one JSON file with the arm's limits and frames, the camera, the benches.

A rig file is a JSON object with the sections ``robot`` and ``camera``
(required) and one section per bench, named by the task definitions
(the ``bench`` of a :class:`~activetouch.tasks.registry.TaskDefinition`) and read by
the schema the definition supplies: ``hardware`` knows no task. Every field
is checked when the file is read, unknown fields included (a misspelt
``safe_pose`` is an error, not a silent default), and an error names the
file and the field. ``docs/hardware.md`` lists every field;
``docs/rig-example.json`` is a complete example.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.abb_protocol import DEFAULT_PORT
from activetouch.hardware.frame_processing import FrameProcessor
from activetouch.hardware.pin_detection import PinDetector
from activetouch.hardware.rig_section import (
    POSE,
    TRIPLE,
    Bench,
    BenchSchema,
    RigConfigError,
    RigSection,
    parse_number,
    parse_positive,
    parse_vector,
)
from activetouch.hardware.robot import KeepOutCylinder, UnsafeMoveError, WorkspaceLimits
from activetouch.hardware.transforms import check_euler

SIM = "sim"
"""The robot address and camera source of the simulated rig."""


@dataclass(frozen=True)
class RobotAddress:
    """Where the arm is: the simulated controller (``sim``) or an ABB controller.

    Examples
    --------
    >>> RobotAddress.parse("abb://192.168.125.1:5000")
    RobotAddress(host='192.168.125.1', port=5000)
    >>> RobotAddress.parse("abb://[::1]").port, RobotAddress.parse("sim").simulated
    (5000, True)
    """

    host: str | None
    port: int | None

    @property
    def simulated(self) -> bool:
        """Whether this is the in-process simulated controller."""
        return self.host is None

    @classmethod
    def parse(cls, text: str) -> RobotAddress:
        """``sim``, or ``abb://HOST:PORT`` (``abb://HOST`` means port 5000)."""
        text = str(text).strip()
        if text == SIM:
            return cls(None, None)
        expected = f"a robot address is abb://HOST:PORT or {SIM}, got {text!r}"
        try:
            parts = urlsplit(text)
            port = parts.port
        except ValueError:
            raise RigConfigError(f"{expected} (the port must be a number 1-65535)") from None
        if parts.scheme != "abb" or not parts.hostname:
            raise RigConfigError(expected)
        if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username:
            raise RigConfigError(f"{expected} (nothing may follow the port)")
        if port == 0:
            raise RigConfigError(f"{expected} (the port must be a number 1-65535)")
        return cls(parts.hostname, DEFAULT_PORT if port is None else port)

    def __str__(self) -> str:
        if self.simulated:
            return SIM
        host = f"[{self.host}]" if ":" in str(self.host) else self.host
        return f"abb://{host}:{self.port}"


def parse_camera_source(text: str | int) -> int | str:
    """A camera source: ``sim``, a device index (digits) or a video file path.

    Examples
    --------
    >>> parse_camera_source("0"), parse_camera_source("sim"), parse_camera_source("tap.avi")
    (0, 'sim', 'tap.avi')
    """
    if isinstance(text, bool):
        raise RigConfigError(f"a camera source is an index, a file or {SIM}, got {text!r}")
    if isinstance(text, int):
        if text < 0:
            raise RigConfigError(f"a camera index is >= 0, got {text}")
        return text
    text = str(text).strip()
    if not text:
        raise RigConfigError(f"a camera source is an index, a file or {SIM}, got ''")
    return int(text) if text.isdigit() else text


def _speed(v: Any) -> tuple[float, float]:
    linear, angular = parse_vector(2)(v)
    if linear <= 0 or angular <= 0:
        raise ValueError("speeds must be > 0")
    return float(linear), float(angular)


def _int(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError("not an integer")
    return v


# -- the sections -----------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotConfig:
    """The arm: required limits, frames and safe pose; tap and travel speeds.

    Attributes
    ----------
    limits : WorkspaceLimits
        Box, angle bounds, optional keep-out cylinder and speed limits, work frame.
    work_frame : ndarray, shape (6,)
        The work frame in the robot's base frame, mm and degrees.
    tcp : ndarray, shape (6,)
        The tool centre point in the flange frame, mm and degrees.
    safe_pose : ndarray, shape (6,)
        A work-frame pose above everything: where a session starts and ends.
    travel_height : float
        Work-frame z at which the arm moves between objects, mm (the safe
        pose's z unless given).
    tap_speed, travel_speed : (float, float)
        Linear (mm/s) and angular (deg/s) speeds of taps and nearby moves, and
        of moves between objects.
    euler : str
        Euler convention of every pose.
    address : str or None
        ``abb://HOST:PORT`` (the command line's ``--robot`` wins).
    timeout, move_timeout : float
        Seconds to wait for a reply to a command, and for a move to finish.
    """

    limits: WorkspaceLimits
    work_frame: np.ndarray
    tcp: np.ndarray
    safe_pose: np.ndarray
    travel_height: float
    tap_speed: tuple[float, float]
    travel_speed: tuple[float, float]
    euler: str = "xyz"
    address: str | None = None
    timeout: float = 5.0
    move_timeout: float = 60.0

    @classmethod
    def _read(cls, s: RigSection) -> RobotConfig:
        address = s.get("address", lambda v: str(RobotAddress.parse(v)), "abb://HOST:PORT", None)
        euler = s.get("euler", check_euler, "an Euler sequence like 'xyz'", "xyz")
        limits = _limits(s.section("limits"))
        work_frame = s.get("work_frame", parse_vector(6), f"{POSE} in the base frame")
        tcp = s.get("tcp", parse_vector(6), f"{POSE} in the flange frame")
        safe_pose = s.get("safe_pose", parse_vector(6), f"{POSE} inside the limits")
        travel = s.get("travel_height", parse_number, "a work-frame z, mm", float(safe_pose[2]))
        tap_speed = s.get("tap_speed", _speed, "[linear mm/s, angular deg/s]")
        travel_speed = s.get("travel_speed", _speed, "[linear mm/s, angular deg/s]", tap_speed)
        timeout = s.get("timeout", parse_positive, "seconds > 0", 5.0)
        move_timeout = s.get("move_timeout", parse_positive, "seconds > 0", 60.0)
        s.done()
        try:
            limits.check_pose(safe_pose)
        except ValueError as exc:
            s.fail(f"is outside the limits: {exc}", "safe_pose")
        if not limits.low[2] <= travel <= limits.high[2]:
            s.fail(f"{travel:g} mm is outside the limits' z range", "travel_height")
        for key, speed in (("tap_speed", tap_speed), ("travel_speed", travel_speed)):
            try:
                limits.check_speed(*speed)
            except ValueError as exc:
                s.fail(f"breaks the limits: {exc}", key)
        return cls(
            limits,
            work_frame,
            tcp,
            safe_pose,
            travel,
            tap_speed,
            travel_speed,
            euler,
            address,
            timeout,
            move_timeout,
        )

    def check_sites(self, poses: ArrayLike, depth: float, clearance: float) -> None:
        """Refuse tap sites whose approach, touch, press or travel pose is outside the limits.

        Run before the arm moves, this finds a bad site before the first tap
        rather than in the middle of a session; every move is checked again
        when it is sent (paths against the keep-out cylinder included).

        Examples
        --------
        >>> robot = RigConfig.load("docs/rig-example.json").robot
        >>> sites = [[600, 0, 0, 0, 0, 0], [700, 0, 0, 0, 0, 0]]
        >>> robot.check_sites(sites, depth=4, clearance=5)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        activetouch.hardware.robot.UnsafeMoveError: tap site 1 at [700.0, 0.0, 0.0] mm: its ...
        """
        for i, pose in enumerate(np.atleast_2d(np.asarray(poses, dtype=float))):
            for name, z in (
                ("approach", pose[2] + clearance),
                ("touch", pose[2]),
                ("press", pose[2] - depth),
                ("travel", self.travel_height),
            ):
                try:
                    self.limits.check_pose(np.r_[pose[:2], z, pose[3:]])
                except UnsafeMoveError as exc:
                    raise UnsafeMoveError(
                        f"tap site {i} at {pose[:3].round(3).tolist()} mm: its {name} pose is "
                        f"unsafe: {exc}"
                    ) from None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (the rig file's ``robot`` section, every field)."""
        lim = self.limits
        keep = lim.keep_out
        return {
            "address": self.address,
            "euler": self.euler,
            "limits": {
                "low": lim.low.tolist(),
                "high": lim.high.tolist(),
                "angle_low": lim.angle_low.tolist(),
                "angle_high": lim.angle_high.tolist(),
                "max_linear_speed": lim.max_linear_speed,
                "max_angular_speed": lim.max_angular_speed,
                "keep_out": None
                if keep is None
                else {
                    "centre": [float(c) for c in keep.centre],
                    "radius": keep.radius,
                    "z_min": keep.z_min if np.isfinite(keep.z_min) else None,
                    "z_max": keep.z_max if np.isfinite(keep.z_max) else None,
                },
            },
            "work_frame": self.work_frame.tolist(),
            "tcp": self.tcp.tolist(),
            "safe_pose": self.safe_pose.tolist(),
            "travel_height": self.travel_height,
            "tap_speed": list(self.tap_speed),
            "travel_speed": list(self.travel_speed),
            "timeout": self.timeout,
            "move_timeout": self.move_timeout,
        }


def _limits(s: RigSection) -> WorkspaceLimits:
    low = s.get("low", parse_vector(3), f"the box's low corner {TRIPLE}")
    high = s.get("high", parse_vector(3), f"the box's high corner {TRIPLE}")
    angle_low = s.get("angle_low", parse_vector(3), "lowest [rx, ry, rz], degrees")
    angle_high = s.get("angle_high", parse_vector(3), "highest [rx, ry, rz], degrees")
    linear = s.get("max_linear_speed", parse_positive, "the highest linear speed, mm/s > 0")
    angular = s.get("max_angular_speed", parse_positive, "the highest angular speed, deg/s > 0")
    keep = s.section("keep_out", required=False)
    keep_out = None
    if keep is not None:
        centre = keep.get("centre", parse_vector(2), "the axis [x, y], mm")
        radius = keep.get("radius", parse_positive, "a radius, mm > 0")
        z_min = keep.get("z_min", parse_number, "a height, mm", -np.inf)
        z_max = keep.get("z_max", parse_number, "a height, mm", np.inf)
        keep.done()
        try:
            keep_out = KeepOutCylinder((float(centre[0]), float(centre[1])), radius, z_min, z_max)
        except ValueError as exc:
            keep.fail(str(exc))
    s.done()
    try:
        return WorkspaceLimits(low, high, linear, angular, angle_low, angle_high, keep_out)
    except ValueError as exc:
        s.fail(str(exc))


@dataclass(frozen=True)
class CameraConfig:
    """The TacTip camera (see :class:`~activetouch.hardware.TacTipCamera` for each field)."""

    source: int | str | None = None
    frame_size: tuple[int, int] | None = None
    exposure: float | None = None
    warmup: int | None = None
    frames: int = 15
    frame_timeout: float = 2.0
    max_distance: float | None = None
    processing: FrameProcessor = dataclasses.field(default_factory=FrameProcessor)
    detector: PinDetector = dataclasses.field(default_factory=PinDetector)

    @classmethod
    def _read(cls, s: RigSection) -> CameraConfig:
        source = s.get(
            "source", parse_camera_source, f"a device index, a video file or {SIM}", None
        )
        size = s.get(
            "frame_size",
            lambda v: tuple(int(x) for x in parse_vector(2)(v)),
            "[width, height] px",
            None,
        )
        exposure = s.get("exposure", parse_number, "a number (driver units)", None)
        warmup = s.get("warmup", _int, "frames to discard on opening", None)
        frames = s.get("frames", _int, "frames per tap (>= 2)", 15)
        frame_timeout = s.get("frame_timeout", parse_positive, "seconds > 0", 2.0)
        max_distance = s.get("max_distance", parse_positive, "pixels > 0", None)
        processing = s.section("processing", required=False)
        detector = s.section("detector", required=False)
        s.done()
        if frames < 2:
            s.fail(f"must be at least 2, got {frames}", "frames")
        if warmup is not None and warmup < 0:
            s.fail(f"must be >= 0, got {warmup}", "warmup")
        return cls(
            source,
            size,
            exposure,
            warmup,
            frames,
            frame_timeout,
            max_distance,
            _dataclass(FrameProcessor, processing, {"bbox": tuple, "threshold": tuple}),
            _dataclass(PinDetector, detector, {}),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (the rig file's ``camera`` section, every field)."""
        detector = {
            f.name: getattr(self.detector, f.name)
            for f in dataclasses.fields(PinDetector)
            if f.init
        }
        processing = {
            k: None if v is None else list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(self.processing).items()
        }
        return {
            "source": self.source,
            "frame_size": None if self.frame_size is None else list(self.frame_size),
            "exposure": self.exposure,
            "warmup": self.warmup,
            "frames": self.frames,
            "frame_timeout": self.frame_timeout,
            "max_distance": self.max_distance,
            "processing": processing,
            "detector": detector,
        }


def _dataclass(cls: type, s: RigSection | None, convert: dict[str, Callable]) -> Any:
    """A frozen dataclass from a section whose fields are the class's own (checked by it)."""
    if s is None:
        return cls()
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    values = {}
    for name in names:
        if name in s.data and s.data[name] is not None:
            s.read.add(name)
            values[name] = convert.get(name, lambda v: v)(s.data[name])
        else:
            s.read.add(name)
    s.done()
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        s.fail(str(exc))


def registered_bench_schemas() -> dict[str, BenchSchema]:
    """The bench schemas of the registered tasks, by rig file section.

    The task registry is imported here, on first use, so that ``hardware``
    depends on no task at import time.
    """
    from activetouch.tasks.registry import bench_schemas

    return bench_schemas()


@dataclass(frozen=True)
class RigConfig:
    """A rig: the arm, the camera and the benches, read from a JSON rig file.

    Attributes
    ----------
    robot : RobotConfig
    camera : CameraConfig
    benches : mapping of str to Bench
        The benches the file describes, by section name.
    source : str
        Where it was read from (named in errors).

    Examples
    --------
    >>> config = RigConfig.load("docs/rig-example.json")
    >>> config.robot.safe_pose.tolist(), sorted(config.benches)
    ([0.0, 0.0, 50.0, 0.0, 0.0, 0.0], ['curvature', 'orientation'])
    >>> RigConfig.from_dict({"robot": {}, "camera": {}}, source="rig.json")
    Traceback (most recent call last):
    ...
    activetouch.hardware.rig_section.RigConfigError: rig.json: robot.limits is required
    """

    robot: RobotConfig
    camera: CameraConfig
    benches: Mapping[str, Bench] = dataclasses.field(default_factory=dict)
    source: str = "rig config"

    @classmethod
    def from_dict(
        cls,
        data: Any,
        source: str = "rig config",
        schemas: Mapping[str, BenchSchema] | None = None,
    ) -> RigConfig:
        """Read and check a rig description (the parsed JSON); :class:`RigConfigError` if bad.

        ``schemas`` maps each bench section a rig file may hold to the
        schema that reads it; by default those of the registered tasks
        (:func:`registered_bench_schemas`).
        """
        schemas = registered_bench_schemas() if schemas is None else dict(schemas)
        top = RigSection(data, "", source)
        robot = RobotConfig._read(top.section("robot"))
        camera = CameraConfig._read(top.section("camera"))
        sections = {name: top.section(name, required=False) for name in schemas}
        top.done()
        benches = {
            name: schemas[name](section)
            for name, section in sections.items()
            if section is not None
        }
        heights = [("robot.travel_height", robot.travel_height)]
        heights.append(("robot.safe_pose's z", float(robot.safe_pose[2])))
        for name, bench in benches.items():
            top_z = max(float(p[2]) for p in bench.protocol().poses()) + bench.clearance
            for what, z in heights:
                if z < top_z:
                    raise RigConfigError(
                        f"{source}: {what}, {z:g} mm, is below the {name} bench's approach "
                        f"height of {top_z:g} mm: the arm would move across the objects"
                    )
        return cls(robot, camera, benches, source)

    @classmethod
    def load(
        cls, path: str | os.PathLike, schemas: Mapping[str, BenchSchema] | None = None
    ) -> RigConfig:
        """Read a rig file (``schemas`` as in :meth:`from_dict`)."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise RigConfigError(f"cannot read the rig file {path}: {exc.strerror}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RigConfigError(f"{path}: not valid JSON: {exc}") from None
        return cls.from_dict(data, source=str(path), schemas=schemas)

    def to_dict(self, connection: bool = True) -> dict[str, Any]:
        """Plain JSON, defaults filled in; ``connection=False`` drops address and camera source."""
        out = {"robot": self.robot.to_dict(), "camera": self.camera.to_dict()}
        for name, bench in self.benches.items():
            out[name] = bench.to_dict()
        if not connection:
            out["robot"].pop("address")
            out["camera"].pop("source")
        return out

    def digest(self) -> str:
        """A short hash of everything but the address and camera source."""
        text = json.dumps(self.to_dict(connection=False), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def bench(self, name: str) -> Bench:
        """The bench of section ``name``, or a one-line error."""
        if name in self.benches:
            return self.benches[name]
        known = registered_bench_schemas()
        if name not in known:
            raise RigConfigError(f"rigs have {' and '.join(known)} benches, not {name!r}")
        raise RigConfigError(f"{self.source} has no {name!r} section: the {name} task's bench")
