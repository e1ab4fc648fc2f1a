"""Tap collection: run a protocol of tap sites with any robot and sensor.

The protocols of the tasks (where a task taps, and how its taps are
labelled) live with the tasks, in :mod:`activetouch.tasks.protocols`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.data import TapDataset
from activetouch.hardware.robot import Robot, as_pose
from activetouch.hardware.sensor import TactileSensor


@dataclass(frozen=True)
class TapSite:
    """One tap of a protocol: where to tap and what the tap is labelled.

    Parameters
    ----------
    pose : ndarray, shape (6,)
        Work-frame pose at which the tip touches the surface (mm, degrees).
    labels : mapping of str to float
        The tap's labels (object id, position mm, angle deg, ...).
    """

    pose: np.ndarray
    labels: Mapping[str, float]


@dataclass(frozen=True)
class Protocol:
    """A sequence of taps with a press depth and an approach clearance.

    Parameters
    ----------
    name : str
        Protocol name, stored in the dataset metadata.
    sites : tuple of TapSite
        The taps, in the order they are made.
    depth : float
        Press depth of every tap, mm.
    clearance : float
        Height above each site from which the tip approaches and to which it
        retreats between taps, mm.
    metadata : mapping
        Extra description copied into the dataset.
    """

    name: str
    sites: tuple[TapSite, ...]
    depth: float = 5.0
    clearance: float = 5.0
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.sites:
            raise ValueError("a protocol needs at least one tap site")
        if not (self.depth > 0 and self.clearance >= 0):
            raise ValueError("need depth > 0 and clearance >= 0 (mm)")
        names = set(self.sites[0].labels)
        if any(set(s.labels) != names for s in self.sites):
            raise ValueError("every tap site must carry the same label names")

    def __len__(self) -> int:
        return len(self.sites)

    def poses(self) -> np.ndarray:
        """All tap poses, shape (n, 6)."""
        return np.stack([s.pose for s in self.sites])

    def labels(self) -> dict[str, np.ndarray]:
        """All labels, one ``(n,)`` array per name."""
        return {k: np.array([s.labels[k] for s in self.sites]) for k in self.sites[0].labels}

    def subset(self, index: ArrayLike) -> Protocol:
        """The protocol of the selected sites (a boolean mask or indices), in their order.

        Examples
        --------
        >>> sites = [TapSite(np.full(6, x), {"x": x}) for x in (0.0, 1.0, 2.0)]
        >>> p = Protocol("line", tuple(sites))
        >>> p.subset(p.labels()["x"] >= 1).labels()["x"].tolist()
        [1.0, 2.0]
        """
        idx = np.arange(len(self.sites))[np.asarray(index)]
        return Protocol(
            self.name, tuple(self.sites[i] for i in idx), self.depth, self.clearance, self.metadata
        )


def collect(
    robot: Robot,
    sensor: TactileSensor,
    protocol: Protocol,
    progress: bool = True,
    metadata: Mapping[str, Any] | None = None,
) -> TapDataset:
    """Run a protocol: approach, tap and retreat at every site; return the labelled taps.

    Every move goes through the robot's limit-checked :meth:`Robot.move_linear`.

    Parameters
    ----------
    robot : Robot
        Real or simulated.
    sensor : TactileSensor
        Real or simulated.
    protocol : Protocol
        What to tap, and how deep.
    progress : bool
        Show a progress bar on stderr.
    metadata : mapping, optional
        Extra metadata for the dataset (e.g. the sensor's serial number).
    """
    from tqdm.auto import tqdm

    taps = []
    for site in tqdm(protocol.sites, desc=protocol.name, unit="tap", disable=not progress):
        above = approach_pose(site.pose, protocol.clearance)
        robot.move_linear(above)
        taps.append(sensor.tap(robot, site.pose, protocol.depth))
        robot.move_linear(above)
    return TapDataset(
        np.stack(taps), protocol.labels(), collection_metadata(robot, sensor, protocol, metadata)
    )


def approach_pose(pose: ArrayLike, clearance: float) -> np.ndarray:
    """The pose ``clearance`` mm above a tap pose (along the work frame's +z)."""
    above = as_pose(pose).copy()
    above[2] += clearance
    return above


def collection_metadata(
    robot: Robot,
    sensor: TactileSensor,
    protocol: Protocol,
    metadata: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The metadata :func:`collect` gives a dataset: protocol, depth, units, devices, extras."""
    return {
        "protocol": protocol.name,
        "depth_mm": protocol.depth,
        "units": {"taps": "pixels", "position": "mm", "angle": "deg"},
        "sensor": type(sensor).__name__,
        "robot": type(robot).__name__,
        **dict(protocol.metadata),
        **dict(metadata or {}),
    }
