"""Online learning: the policy search of ``activetouch learn`` with every episode on a rig."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.data import TapDataset
from activetouch.experiments.rig_setup import devices, open_rig, rig_config
from activetouch.experiments.task_spec import make_task
from activetouch.hardware.rig import RigConfig, RigConfigError
from activetouch.tasks.datasets import TaskData
from activetouch.tasks.perception import FocalPerceptionTask
from activetouch.tasks.registry import task_definition, task_definitions
from activetouch.tasks.rig_world import RigWorld


def online_tasks() -> tuple[str, ...]:
    """The registered tasks that learn online: those whose definition names a rig bench."""
    return tuple(d.name for d in task_definitions() if d.bench is not None)


def _bench_section(task: str) -> str:
    bench = task_definition(task).bench
    if bench is None:
        raise RigConfigError(f"online learning runs {' and '.join(online_tasks())}, not {task}")
    return bench


ONLINE_EVALUATE = 10
"""Fresh episodes that estimate a recommendation's return online by default (robot time each)."""

ONLINE_SIM_SEED = 2
"""Seed of the simulated tip's noise online (collections use 0 for train and 1 for test)."""

CONNECTION = "connection.json"
"""The file of a learning directory that records the robot, camera and time scale it ran on."""


def data_digest(dataset: TapDataset) -> str:
    """A short hash of a dataset's taps and labels."""
    h = hashlib.sha256(np.ascontiguousarray(dataset.taps).tobytes())
    for name in sorted(dataset.labels):
        h.update(name.encode())
        h.update(np.ascontiguousarray(dataset.labels[name], dtype=float).tobytes())
    return h.hexdigest()[:16]


def training_data(task: str, path: str | os.PathLike) -> TapDataset:
    """The ``--train`` taps of an online task, checked against the task's labels."""
    train = TapDataset.load(path)
    config_task = train.metadata.get("task")
    if config_task is not None and config_task != task:
        raise RigConfigError(f"{path} holds {config_task} taps, not {task} taps")
    needed = set(task_definition(task).labels)
    if not needed <= set(train.labels):
        raise RigConfigError(
            f"{path} has labels {sorted(train.labels)}; the {task} task needs {sorted(needed)}"
        )
    return train


def online_arguments(
    task: str, rig: str | None, robot: str | None, train: str | os.PathLike
) -> dict[str, Any]:
    """The ``online`` entry of a run's task arguments: the rig and the training data.

    Recorded in the run's ``config.json``, it is what ``--resume`` rebuilds
    the task from; the robot address and camera source are not part of it
    (they are in ``connection.json``, and may change on a resume).
    """
    section = _bench_section(task)
    config = rig_config(rig, robot)
    config.bench(section)
    data = training_data(task, train)
    return {
        "rig": config.to_dict(connection=False),
        "train": str(Path(train).resolve()),
        "train_digest": data_digest(data),
    }


@dataclass
class OnlineSpec:
    """A task whose episodes run on a rig, as :func:`~activetouch.experiments.learn` takes it.

    Like :class:`~activetouch.experiments.TaskSpec` it has ``name``,
    ``arguments`` (recorded in ``config.json``) and ``task``, and is the
    objective of the search; unlike it, it holds a live rig, so it runs in
    this process only.
    """

    name: str
    arguments: dict[str, Any]
    task: FocalPerceptionTask

    def __call__(self, theta: np.ndarray, rng: np.random.Generator) -> float:
        return self.task.objective(theta, rng)

    def __repr__(self) -> str:
        return repr(self.task)


def tap_features(tap: np.ndarray) -> np.ndarray:
    """The observation of one rig tap: the tasks' features (mean pin displacement), (2 * pins,)."""
    return FocalPerceptionTask.features(TapDataset(tap[None]))[0]


def _connection(
    out: Path, robot: str | None, camera: str | None, time_scale: float | None
) -> dict[str, Any]:
    path = out / CONNECTION
    recorded = json.loads(path.read_text()) if path.is_file() else {}
    chosen = {"robot": robot, "camera": camera, "time_scale": time_scale}
    connection = {
        **{"robot": None, "camera": None, "time_scale": 1.0},
        **recorded,
        **{k: v for k, v in chosen.items() if v is not None},
    }
    tmp = path.with_name(CONNECTION + ".tmp")
    tmp.write_text(json.dumps(connection, indent=2))
    tmp.replace(path)
    return connection


@contextlib.contextmanager
def online_session(
    name: str,
    arguments: dict[str, Any],
    out: str | os.PathLike,
    robot: str | None = None,
    camera: str | None = None,
    time_scale: float | None = None,
    echo: Callable[[str], None] = lambda text: print(text, file=sys.stderr),
) -> Iterator[OnlineSpec]:
    """Open the rig of a run's ``online`` arguments and yield its task as an :class:`OnlineSpec`.

    The agent is the task's usual one (a histogram filter over position x
    class) with its likelihood fitted on the training taps; the world is a
    :class:`~activetouch.tasks.rig_world.RigWorld` on the rig, over the
    training data's classes and position range (checked against the limits
    before the arm moves), with the camera tracking the pins in the training
    data's order. On leaving the block (normally, on an exception, Ctrl-C or
    SIGTERM) the arm returns to its safe pose.

    Parameters
    ----------
    name : str
        The task.
    arguments : dict
        The task arguments, with the ``online`` entry of :func:`online_arguments`.
    out : path
        The learning directory; ``connection.json`` there records the devices.
    robot, camera : str, optional
        Override the recorded (or the rig file's) robot address and camera source.
    time_scale : float, optional
        Real seconds per simulated second, for the simulated robot.
    echo : callable
        Where the session's messages go (stderr by default).
    """
    online = arguments["online"]
    out = Path(out)
    config = RigConfig.from_dict(online["rig"], source=str(out / "config.json"))
    train = training_data(name, online["train"])
    if data_digest(train) != online["train_digest"]:
        raise RigConfigError(
            f"the training data {online['train']} changed since this run started "
            f"(digest {data_digest(train)}, recorded {online['train_digest']})"
        )
    connection = _connection(out, robot, camera, time_scale)
    address, source = devices(config, connection["robot"], connection["camera"])
    reference = train.metadata.get("reference_pins")
    bench = config.bench(_bench_section(name))
    classes, positions = np.unique(train.label(bench.what)), np.unique(train.label(bench.where))
    ends = [bench.pose(k, x) for k in classes for x in (positions[0], positions[-1])]
    config.robot.check_sites(ends, bench.depth, bench.clearance)
    with open_rig(
        config,
        name,
        address,
        source,
        echo,
        reference=reference,
        time_scale=connection["time_scale"],
        sim_seed=ONLINE_SIM_SEED,
    ) as rig:
        if rig.camera.reference.shape[0] != train.pins:
            raise RigConfigError(
                f"the camera tracks {rig.camera.reference.shape[0]} pins, the training "
                f"taps have {train.pins}: collect the training data with this camera"
            )
        world = RigWorld(rig.robot, rig.camera, bench, classes, positions, tap_features, rig.travel)
        task_arguments = {k: v for k, v in arguments.items() if k != "online"}
        task = make_task(name, **task_arguments, data=TaskData(train, None, None), world=world)
        yield OnlineSpec(name, arguments, task)
