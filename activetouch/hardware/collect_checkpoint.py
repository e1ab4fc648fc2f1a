"""Resumable tap collection: each finished tap is on disk at once, so a stopped session goes on."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from activetouch.data import DatasetError, TapDataset
from activetouch.hardware.collect import (
    Protocol,
    approach_pose,
    collect,
    collection_metadata,
)
from activetouch.hardware.robot import Robot
from activetouch.hardware.sensor import TactileSensor

CHECKPOINT_FORMAT = "activetouch.collection-checkpoint"
CHECKPOINT_VERSION = 1
_SITE = re.compile(r"^site-(\d{6})\.npz$")


class CheckpointError(DatasetError):
    """A checkpoint that belongs to another collection, or is damaged."""


def protocol_digest(protocol: Protocol) -> str:
    """A short hash of a protocol's poses, labels, depth and clearance."""
    h = hashlib.sha256(np.ascontiguousarray(protocol.poses()).tobytes())
    for name, values in sorted(protocol.labels().items()):
        h.update(name.encode())
        h.update(np.ascontiguousarray(values, dtype=float).tobytes())
    h.update(np.array([protocol.depth, protocol.clearance]).tobytes())
    return h.hexdigest()[:16]


class CollectionCheckpoint:
    """The taps of a collection so far: a directory with a header and one file per tap.

    ``header.json`` holds the collection's identity (which protocol, rig and
    camera settings; a resume must match it) and extras recorded when it
    started (the camera's reference pins, so a resumed session tracks the
    pins in the same order). Each finished tap ``i`` is ``site-00000i.npz``
    (arrays ``tap`` and ``lost_pins``), written to a temporary name and
    renamed, so after a crash, even SIGKILL, a tap file is whole or absent.
    Files are read with ``allow_pickle=False``.

    Parameters
    ----------
    directory : path
        Where the checkpoint lives (created by :meth:`open`).
    identity : mapping
        JSON description that a resumed collection must share.

    Examples
    --------
    >>> import tempfile
    >>> cp = CollectionCheckpoint(Path(tempfile.mkdtemp()) / "data.npz.partial", {"task": "t"})
    >>> cp.open({"reference_pins": [[0.0, 0.0]]})
    0
    >>> cp.save(0, np.zeros((15, 1, 2)), lost_pins=0)
    >>> CollectionCheckpoint(cp.directory, {"task": "t"}).open({})
    1
    """

    def __init__(self, directory: str | os.PathLike, identity: Mapping[str, Any]) -> None:
        self.directory = Path(directory)
        self.identity = json.loads(json.dumps(dict(identity)))
        self.extra: dict[str, Any] = {}

    @property
    def header_path(self) -> Path:
        return self.directory / "header.json"

    def exists(self) -> bool:
        """Whether a collection has been started here."""
        return self.header_path.is_file()

    def read_extra(self) -> dict[str, Any]:
        """The extras of an existing checkpoint, after checking that it is this collection's."""
        header = self._header()
        return dict(header.get("extra", {}))

    def _header(self) -> dict[str, Any]:
        try:
            header = json.loads(self.header_path.read_text())
        except (OSError, ValueError) as exc:
            raise CheckpointError(f"{self.header_path} is unreadable: {exc}") from None
        if header.get("format") != CHECKPOINT_FORMAT or header.get("version") != CHECKPOINT_VERSION:
            raise CheckpointError(f"{self.header_path} is not a collection checkpoint this reads")
        if header.get("identity") != self.identity:
            old, new = header.get("identity", {}), self.identity
            changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            raise CheckpointError(
                f"{self.directory} holds a partial collection of a different protocol or rig "
                f"(differs in {', '.join(changed)}); finish it with the command that started it, "
                "or delete that directory to start again"
            )
        return header

    def open(self, extra: Mapping[str, Any]) -> int:
        """Start the checkpoint (recording ``extra``) or continue it; returns the taps done."""
        if self.exists():
            self.extra = self.read_extra()
            return self.done()
        self.directory.mkdir(parents=True, exist_ok=True)
        self.extra = json.loads(json.dumps(dict(extra)))
        header = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "identity": self.identity,
            "extra": self.extra,
        }
        tmp = self.header_path.with_name("header.json.tmp")
        tmp.write_text(json.dumps(header, indent=1))
        os.replace(tmp, self.header_path)
        return 0

    def done(self) -> int:
        """Number of taps saved: sites ``0 .. done - 1`` (they must have no gap)."""
        found = sorted(
            int(m.group(1)) for p in self.directory.iterdir() if (m := _SITE.match(p.name))
        )
        if found != list(range(len(found))):
            missing = sorted(set(range(max(found) + 1)) - set(found))
            raise CheckpointError(f"{self.directory} lacks tap files {missing[:5]}: it is damaged")
        return len(found)

    def _site(self, index: int) -> Path:
        return self.directory / f"site-{index:06d}.npz"

    def save(self, index: int, tap: np.ndarray, lost_pins: int | None) -> None:
        """Write tap ``index`` (whole, then renamed into place)."""
        final = self._site(index)
        tmp = final.with_name(final.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                tap=np.asarray(tap, dtype=float),
                lost_pins=np.int64(-1 if lost_pins is None else lost_pins),
            )
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)

    def load(self) -> tuple[np.ndarray, list[int | None]]:
        """All saved taps, ``(n, frames, pins, 2)``, and the pins each lost (None: not reported)."""
        taps, lost = [], []
        for i in range(self.done()):
            tap, n = self._read_site(i)
            taps.append(tap)
            lost.append(n)
        return np.stack(taps), [None if n < 0 else n for n in lost]

    def check(self) -> int:
        """Read every saved tap (:class:`CheckpointError` for a damaged one); the taps done.

        Called before a continued collection moves the arm, so a damaged
        checkpoint stops it before the first move, not after the last.
        """
        self.read_extra()
        done = self.done()
        shapes = {self._read_site(i)[0].shape for i in range(done)}
        if len(shapes) > 1:
            raise CheckpointError(f"{self.directory} holds taps of different shapes: damaged")
        return done

    def _read_site(self, index: int) -> tuple[np.ndarray, int]:
        path = self._site(index)
        try:
            with np.load(path, allow_pickle=False) as z:
                return np.asarray(z["tap"], dtype=float), int(z["lost_pins"])
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
            raise CheckpointError(
                f"{path} is damaged (not a tap saved by this collection); delete it and the "
                "same command retakes that tap"
            ) from None

    def remove(self) -> None:
        """Delete the checkpoint (once the dataset is safely written)."""
        shutil.rmtree(self.directory, ignore_errors=True)


def collect_with_checkpoint(
    robot: Robot,
    sensor: TactileSensor,
    protocol: Protocol,
    checkpoint: CollectionCheckpoint,
    *,
    travel: Callable[[np.ndarray], None] | None = None,
    group: str | None = None,
    progress: bool = True,
    metadata: Mapping[str, Any] | None = None,
) -> TapDataset:
    """Run the protocol's remaining sites through :func:`~activetouch.hardware.collect.collect`.

    Sites ``checkpoint.done() ..`` are tapped one at a time, each saved to
    the checkpoint as soon as it is made; the dataset holds every site, in
    protocol order, with the taps of earlier sessions. Before the first site
    of a session and whenever the ``group`` label changes (a new object or
    angle), the arm goes to the site's approach pose by ``travel`` (up and
    over, :meth:`~activetouch.hardware.rig_session.Rig.travel`) instead of a
    straight move near the objects.

    Parameters
    ----------
    robot, sensor
        The rig's arm and sensor.
    protocol : Protocol
        Every site of the collection.
    checkpoint : CollectionCheckpoint
        Opened (:meth:`CollectionCheckpoint.open`).
    travel : callable, optional
        ``travel(pose)`` moves to an approach pose by a safe route.
    group : str, optional
        The label whose change calls for ``travel``.
    progress : bool
        A progress bar on stderr.
    metadata : mapping, optional
        Added to the dataset's metadata.
    """
    from tqdm.auto import tqdm

    start = checkpoint.done()
    bar = tqdm(
        total=len(protocol), initial=start, desc=protocol.name, unit="tap", disable=not progress
    )
    previous = None
    with bar:
        for i in range(start, len(protocol)):
            site = protocol.sites[i]
            key = site.labels[group] if group is not None else None
            if travel is not None and (i == start or key != previous):
                travel(approach_pose(site.pose, protocol.clearance))
            previous = key
            tap = collect(robot, sensor, protocol.subset([i]), progress=False).taps[0]
            capture = getattr(sensor, "last_capture", None)
            checkpoint.save(i, tap, None if capture is None else capture.lost_pins)
            bar.update(1)
    taps, lost = checkpoint.load()
    meta = collection_metadata(robot, sensor, protocol, {**dict(metadata or {}), "lost_pins": lost})
    return TapDataset(taps, protocol.labels(), meta)
