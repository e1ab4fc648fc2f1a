"""One section of a rig file being read, the parsers of its fields, and the bench contract.

Light on purpose (no OpenCV): the task layer's bench schemas read their rig
file sections with :class:`RigSection` without loading the camera code.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any, NoReturn, Protocol

import numpy as np
from numpy.typing import ArrayLike

from activetouch.errors import ActiveTouchError
from activetouch.hardware.collect import Protocol as TapProtocol


class RigConfigError(ActiveTouchError, ValueError):
    """A rig file, robot address or camera source that is missing, malformed or unsafe."""


# -- reading JSON sections ------------------------------------------------------------------------

_MISSING = object()


class RigSection:
    """A JSON object being read field by field; errors name the file and the field's path.

    A bench schema reads its section with :meth:`get` (and :meth:`section`
    for nested objects), then calls :meth:`done`, which refuses unknown
    fields; :meth:`fail` raises :class:`RigConfigError` naming the field.
    """

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path, self.source = path, source
        if not isinstance(data, Mapping):
            self.fail(f"must be a JSON object, got {type(data).__name__}")
        self.data = data
        self.read: set[str] = set()

    def fail(self, problem: str, key: str | None = None) -> NoReturn:
        where = self.path if key is None else f"{self.path}.{key}" if self.path else key
        raise RigConfigError(f"{self.source}: {where or 'the rig'} {problem}")

    def get(self, key: str, parse: Callable[[Any], Any], what: str, default: Any = _MISSING) -> Any:
        """The field ``key`` parsed by ``parse``; ``what`` says what is expected, for errors."""
        self.read.add(key)
        if key not in self.data or self.data[key] is None:
            if default is _MISSING:
                self.fail(f"is required: {what}", key)
            return default
        try:
            return parse(self.data[key])
        except (TypeError, ValueError) as exc:
            self.fail(f"must be {what}, got {json.dumps(self.data[key])} ({exc})", key)

    def section(self, key: str, required: bool = True) -> RigSection | None:
        self.read.add(key)
        if key not in self.data or self.data[key] is None:
            if required:
                self.fail("is required", key)
            return None
        path = f"{self.path}.{key}" if self.path else key
        return RigSection(self.data[key], path, self.source)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.read)
        if unknown:
            known = ", ".join(sorted(self.read))
            self.fail(f"has unknown field(s) {', '.join(unknown)}; the fields are {known}")


def parse_number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        raise ValueError("not a finite number")
    return float(v)


def parse_positive(v: Any) -> float:
    x = parse_number(v)
    if x <= 0:
        raise ValueError("not > 0")
    return x


def parse_vector(n: int) -> Callable[[Any], np.ndarray]:
    def parse(v: Any) -> np.ndarray:
        if not isinstance(v, list) or len(v) != n:
            raise ValueError(f"not a list of {n} numbers")
        return np.array([parse_number(x) for x in v])

    return parse


def parse_poses(v: Any) -> tuple[np.ndarray, ...]:
    if not isinstance(v, list) or not v:
        raise ValueError("not a non-empty list of poses")
    return tuple(parse_vector(6)(p) for p in v)


POSE = "a pose [x, y, z mm, rx, ry, rz deg]"
TRIPLE = "[x, y, z], mm"


class Bench(Protocol):
    """A task's bench: where its objects are on the rig, and how it is tapped.

    Attributes
    ----------
    task : str
        The task whose bench it is (names the bench in logs).
    where, what : str
        The label names of a tap's position and of its class (object or angle).
    depth, clearance : float
        Press depth and approach clearance of a tap, mm.
    """

    task: str
    where: str
    what: str
    depth: float
    clearance: float

    def pose(self, what: float, where: float) -> np.ndarray:
        """The work-frame tap pose of class ``what`` at position ``where`` (mm, degrees)."""
        ...

    def protocol(
        self, positions: ArrayLike | None = None, classes: ArrayLike | None = None
    ) -> TapProtocol:
        """The bench's collection protocol, optionally at chosen positions and classes."""
        ...

    def scene(self) -> Any:
        """The bench as a simulated scene (for the simulated camera)."""
        ...

    def to_dict(self) -> dict:
        """Plain-JSON form (the bench's rig file section)."""
        ...


BenchSchema = Callable[[RigSection], Bench]
"""Reads and checks one bench section of a rig file (a task definition's ``bench_schema``)."""
