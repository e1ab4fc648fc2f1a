"""The tasks' tap datasets, collected from the simulated TacTip on first use and cached."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from activetouch.data import FORMAT_VERSION, DatasetError, TapDataset
from activetouch.errors import CacheError
from activetouch.hardware.collect import Protocol, collect
from activetouch.hardware.robot import WorkspaceLimits
from activetouch.hardware.sim import Cylinder, Disk, Scene, SimulatedRobot, SimulatedTacTip

CYLINDER_DIAMETERS = (30.0, 40.0, 50.0, 60.0, 70.0)
"""Diameters of the five cylinders of section 4.1.1, mm."""

CYLINDER_SPACING = 150.0
"""Distance between neighbouring cylinder axes on the simulated bench, mm."""

DISK_RADIUS = 54.0
"""Radius of the disk of sections 4.2-4.3, mm."""

EDGE_POSITION = 10.0
"""Radial position label of the disk's edge in the orientation recordings, mm."""

SIM_LIMITS = WorkspaceLimits(
    low=[-100.0, -100.0, -20.0],
    high=[800.0, 100.0, 60.0],
    max_linear_speed=200.0,
    max_angular_speed=180.0,
    angle_low=[-1.0, -1.0, -180.0],
    angle_high=[1.0, 1.0, 180.0],
)
"""Workspace of the simulated bench (work frame, mm and degrees)."""

# bump when the simulation changes in a way its parameters do not show; 3: taps no longer
# depend on the BLAS thread setting (version 2's two-thread products rounded some by 1 ulp)
_SIM_VERSION = 3


class TaskData(NamedTuple):
    """The three recordings of a task: fit the likelihood, calibrate it, replay episodes."""

    train: TapDataset
    validation: TapDataset | None
    test: TapDataset


def cache_dir(path: str | os.PathLike | None = None) -> Path:
    """The dataset cache: ``path``, else ``$ACTIVETOUCH_CACHE``, else ``~/.cache/activetouch``."""
    if path is not None:
        return Path(path)
    env = os.environ.get("ACTIVETOUCH_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "activetouch"


def curvature_scene() -> tuple[Scene, list[np.ndarray]]:
    """The five cylinders side by side, and the pose over each axis (top at z = 0)."""
    cylinders, poses = [], []
    for k, d in enumerate(CYLINDER_DIAMETERS):
        cylinders.append(Cylinder(d / 2, axis_x=k * CYLINDER_SPACING))
        poses.append(np.array([k * CYLINDER_SPACING, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return Scene(cylinders), poses


def orientation_scene() -> tuple[Disk, np.ndarray]:
    """The 54 mm disk centred at the origin, and the pose over its edge point at +x."""
    return Disk(DISK_RADIUS), np.array([DISK_RADIUS, 0.0, 0.0, 0.0, 0.0, 0.0])


def _collect_sim(
    sensor: SimulatedTacTip, protocol: Protocol, seed: int, progress: bool
) -> TapDataset:
    robot = SimulatedRobot(SIM_LIMITS, pose=[0.0, 0.0, 40.0, 0.0, 0.0, 0.0])
    meta = {"seed": seed, "simulator": sensor.config()}
    return collect(robot, sensor, protocol, progress=progress, metadata=meta)


def _cached(name: str, key: dict, build, directory: Path) -> TapDataset:
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:12]
    path = directory / f"{name}-{digest}.npz"
    if path.is_file():
        try:
            return TapDataset.load(path)
        except DatasetError:
            path.unlink()  # a corrupt cache entry is rebuilt, never trusted
    ds = build()
    try:
        ds.save(path)
    except OSError as exc:
        raise CacheError(
            f"cannot write the dataset cache {directory}: {exc.strerror or exc}; "
            "set ACTIVETOUCH_CACHE to a writable directory"
        ) from None
    return ds


def simulated_datasets(
    task: str,
    seed: int = 0,
    directory: str | os.PathLike | None = None,
    progress: bool = False,
    validation: bool = True,
) -> TaskData:
    """Training, validation and test sets of a task, collected from the simulated TacTip.

    The three sets are collected separately (independent sensor noise), like
    the dissertation's separate training and test runs; the validation set
    calibrates the likelihood. Each set is cached on disk under a name that
    encodes the task, the seed and the simulator version.

    Parameters
    ----------
    task : str
        A registered task (:mod:`~activetouch.tasks.registry`) whose data
        set has a simulated scene and protocol (the contour task learns from
        the orientation data).
    seed : int
        Seed of the training set's noise; validation and test use ``seed + 2``
        and ``seed + 1``.
    directory : path, optional
        Cache directory (see :func:`cache_dir`).
    progress : bool
        Show progress bars while collecting.
    validation : bool
        Also collect the validation set (otherwise it is ``None``).
    """
    # the registry's definitions live in the task modules, which import this one
    from activetouch.tasks.registry import task_definition

    definition = task_definition(task_definition(task).data_name)
    if definition.scene is None or definition.protocol is None:
        raise ValueError(f"task {task!r} has no simulated scene and collection protocol")
    scene, poses = definition.scene()
    protocol = definition.protocol(poses)
    task = definition.name
    directory = cache_dir(directory)
    parts: dict[str, TapDataset | None] = {"validation": None}
    wanted = [("train", seed), ("test", seed + 1)] + ([("validation", seed + 2)] * validation)
    for part, s in wanted:
        sensor = SimulatedTacTip(scene, rng=np.random.default_rng(s))
        key = {
            "task": task,
            "part": part,
            "seed": s,
            "sim": _SIM_VERSION,
            "fmt": FORMAT_VERSION,
            "sensor": sensor.config(),
            "sites": len(protocol),
            "depth": protocol.depth,
        }
        parts[part] = _cached(
            f"{task}-{part}",
            key,
            lambda sensor=sensor, s=s: _collect_sim(sensor, protocol, s, progress),
            directory,
        )
    return TaskData(**parts)
