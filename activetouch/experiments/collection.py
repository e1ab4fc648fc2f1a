"""``activetouch collect``: a task's protocol on a rig, resumable, saved as one tap dataset."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from activetouch.data import TapDataset
from activetouch.errors import ConfigurationError
from activetouch.experiments.rig_setup import devices, open_rig
from activetouch.hardware.collect_checkpoint import (
    CollectionCheckpoint,
    collect_with_checkpoint,
    protocol_digest,
)
from activetouch.hardware.rig import RigConfig
from activetouch.tasks.registry import task_definition

PARTS = ("train", "test")
"""What a collection is for; the simulated tip's noise seed differs between them."""


def parse_values(text: str | None) -> np.ndarray | None:
    """``"a,b,c"`` or ``"start:stop:step"`` (stop included) as numbers; None for None.

    Examples
    --------
    >>> parse_values("-22:-18:1").tolist(), parse_values("0, 90").tolist()
    ([-22.0, -21.0, -20.0, -19.0, -18.0], [0.0, 90.0])
    """
    if text is None:
        return None
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            values = np.round(np.arange(start, stop + step / 2, step), 10)
        else:
            values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ConfigurationError(
            f"expected numbers a,b,c or a range start:stop:step (step > 0), got {text!r}"
        ) from None
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise ConfigurationError(f"expected finite numbers, got {text!r}")
    return values


def partial_path(out: str | os.PathLike) -> Path:
    """The checkpoint directory of an output file: ``data.npz`` -> ``data.npz.partial``."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def collect_dataset(
    task: str,
    config: RigConfig,
    out: str | os.PathLike,
    robot: str | None = None,
    camera: str | None = None,
    positions: ArrayLike | None = None,
    classes: ArrayLike | None = None,
    part: str = "train",
    time_scale: float = 1.0,
    progress: bool = True,
    echo: Callable[[str], None] = lambda text: print(text, file=sys.stderr),
) -> TapDataset:
    """Collect a task's protocol on a rig into ``out`` (a ``.npz`` tap dataset).

    Every site's approach, press and travel poses are checked against the
    limits before the arm moves. Each tap is saved as soon as it is made in
    ``out.partial/``; if the session stops (Ctrl-C, SIGTERM, a crash, even
    SIGKILL), the same call continues after the last saved tap, with the
    camera tracking the pins in the order it started with. The dataset is
    written atomically once every site is done, and the checkpoint removed.
    The arm is back at its safe pose when this returns or raises.

    Parameters
    ----------
    task : str
        A registered task with a rig bench (its definition's ``bench``):
        whose protocol to run.
    config : RigConfig
        The rig.
    out : path
        The dataset to write; refused if it exists.
    robot, camera : str, optional
        ``abb://HOST:PORT`` or ``sim``; a device index, video file or ``sim``
        (the rig file's address and source by default).
    positions : array_like, optional
        Tap positions, mm, in the task's frame (curvature: -40 to 0, axis at
        -20; orientation: 0 to 19.5, edge at 10); all by default.
    classes : array_like, optional
        Object ids (curvature) or edge angles in degrees (orientation); all by default.
    part : {"train", "test"}
        Recorded in the metadata (and seeds the simulated tip's noise).
    time_scale : float
        Real seconds per simulated second, for the simulated robot.
    progress : bool
        A progress bar.
    echo : callable
        Where the session's messages go (stderr by default).

    Returns
    -------
    TapDataset
        Taps ``(n, frames, pins, 2)`` px, labels ``position`` and ``object`` or
        ``angle``, and metadata: the rig, the devices, the camera's reference
        pins, pins lost per tap.
    """
    if part not in PARTS:
        raise ConfigurationError(f"part must be one of {', '.join(PARTS)}, got {part!r}")
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out} exists; collect into a new file (nothing was moved)")
    address, source = devices(config, robot, camera)
    bench = config.bench(task_definition(task).bench or task)
    try:
        protocol = bench.protocol(positions, classes)
    except ValueError as exc:
        raise ConfigurationError(str(exc)) from None
    identity = {
        "task": task,
        "part": part,
        "protocol": protocol_digest(protocol),
        "camera": {k: v for k, v in config.camera.to_dict().items() if k != "source"},
        "frames": {k: config.robot.to_dict()[k] for k in ("work_frame", "tcp", "euler")},
    }
    config.robot.check_sites(protocol.poses(), protocol.depth, protocol.clearance)
    checkpoint = CollectionCheckpoint(partial_path(out), identity)
    reference = None
    if checkpoint.exists():  # every kept tap must be readable before the arm moves
        checkpoint.check()
        reference = checkpoint.read_extra().get("reference_pins")
    try:
        with open_rig(
            config,
            task,
            address,
            source,
            echo,
            reference=reference,
            time_scale=time_scale,
            sim_seed=PARTS.index(part),
        ) as rig:
            done = checkpoint.open({"reference_pins": rig.camera.reference.tolist()})
            if done:
                echo(f"continuing: {done} of {len(protocol)} taps are in {checkpoint.directory}")
            dataset = collect_with_checkpoint(
                rig.robot,
                rig.camera,
                protocol,
                checkpoint,
                travel=rig.travel,
                group=bench.what,
                progress=progress,
                metadata={**rig.metadata(), "task": task, "part": part},
            )
    except KeyboardInterrupt:
        kept = checkpoint.done() if checkpoint.exists() else 0
        echo(
            f"stopped: {kept} of {len(protocol)} taps are kept in {checkpoint.directory}; "
            "the same command continues the collection"
        )
        raise
    dataset.save(out)
    checkpoint.remove()
    return dataset
