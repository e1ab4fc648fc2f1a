"""Read a Bristol tactile data set (frames, ``targets.csv``, ``meta.json``) into a TapDataset."""

from __future__ import annotations

import csv
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from activetouch.data import DatasetError, TapDataset
from activetouch.datasets.pin_layout import PinLayout, find_blobs
from activetouch.tasks.datasets import cache_dir

FRAME_COLUMNS = ("sensor_image", "image_name")
"""Names the frame column goes by in the Bristol data sets (older, newer)."""

POSE_COLUMNS = tuple(f"pose_{i}" for i in range(1, 7)) + tuple(f"move_{i}" for i in range(1, 7))
"""The label columns: sensor pose (x, y, z mm; Rx, Ry, Rz degrees) and shear move."""

_CACHE_VERSION = 1  # bump when the processing changes in a way its parameters do not show
_LAYOUT_FRAMES = 300  # frames the reference layout is fitted on (spread over the set)


@dataclass(frozen=True)
class BristolRecording:
    """One session of a Bristol data set, processed.

    Attributes
    ----------
    folder : Path
        Where the frames and ``targets.csv`` are.
    dataset : TapDataset
        Two "frames" per tap, ``(n, 2, pins, 2)`` pixels: the reference
        layout, then the pins at the bottom of the tap, each matched to its
        reference pin; labels ``pose_1..6``, ``move_1..6`` (mm, degrees) and
        ``row`` (the tap's row of ``targets.csv``, from 0).
    images : ndarray of uint8, shape (n, h, w)
        The binarised frames with everything outside the pins' disk (the
        dome's rim, noise blobs) blacked out.
    found : ndarray of bool, shape (n, pins)
        Whether each pin had its own blob (else it moved with its neighbours).
    mask : ndarray of bool, shape (h, w)
        The pins' disk.
    layout : PinLayout
        The reference layout.
    meta : dict
        ``meta.json``, plus ``frame_column``.
    """

    folder: Path
    dataset: TapDataset
    images: np.ndarray
    found: np.ndarray
    mask: np.ndarray
    layout: PinLayout
    meta: dict[str, Any]

    def __len__(self) -> int:
        return len(self.dataset)

    def label(self, name: str) -> np.ndarray:
        """The ``(n,)`` values of one label (``pose_2``, ...)."""
        return self.dataset.label(name)

    def subset(self, index: np.ndarray) -> BristolRecording:
        """The taps selected by a boolean mask or an index array."""
        idx = np.asarray(index)
        return BristolRecording(
            self.folder,
            self.dataset.subset(idx),
            self.images[idx],
            self.found[idx],
            self.mask,
            self.layout,
            self.meta,
        )


def read_targets(folder: Path) -> tuple[list[str], dict[str, np.ndarray], str]:
    """Frame names and label columns of ``targets.csv``; DatasetError naming the file."""
    path = folder / "targets.csv"
    if not path.is_file():
        raise DatasetError(f"{path} is missing: a Bristol data set needs targets.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    header = list(rows[0]) if rows else []
    if not rows:
        raise DatasetError(f"{path} has no taps")
    column = next((c for c in FRAME_COLUMNS if c in header), None)
    if column is None:
        raise DatasetError(
            f"{path} has no frame column ({' or '.join(FRAME_COLUMNS)}); its columns are {header}"
        )
    missing = [c for c in POSE_COLUMNS if c not in header]
    if missing:
        raise DatasetError(f"{path} lacks the columns {missing}; its columns are {header}")
    labels = {}
    for c in POSE_COLUMNS:
        try:
            labels[c] = np.array([float(r[c]) for r in rows])
        except (TypeError, ValueError) as exc:
            raise DatasetError(f"{path}: column {c!r} is not numeric ({exc})") from None
        if not np.isfinite(labels[c]).all():
            raise DatasetError(f"{path}: column {c!r} has NaN or infinite values")
    return [r[column] for r in rows], labels, column


def _frame_dir(folder: Path) -> Path:
    return folder / "images" if (folder / "images").is_dir() else folder


def _read_frames(folder: Path, names: list[str]) -> np.ndarray:
    images = _frame_dir(folder)
    frames: list[np.ndarray] = []
    for name in names:
        path = images / name
        if not path.is_file():
            raise DatasetError(f"frame {path} (named in {folder / 'targets.csv'}) is missing")
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise DatasetError(f"frame {path} is not a readable image")
        if frames and img.shape != frames[0].shape:
            raise DatasetError(f"frame {path} is {img.shape}; the first frame is {frames[0].shape}")
        _, binary = cv2.threshold(img, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        frames.append(binary)
    return np.stack(frames)


def _rim(frames: np.ndarray, blob_area: float) -> tuple[np.ndarray, float]:
    """Centre (x, y) and inner radius of the dome's rim (a ring lit in most frames), pixels."""
    h, w = frames.shape[1:]
    lit = (frames[:: max(1, len(frames) // 200)] > 0).mean(axis=0) > 0.5
    n, labels, stats, _ = cv2.connectedComponentsWithStats(lit.astype(np.uint8), connectivity=8)
    if n > 1:
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[k, cv2.CC_STAT_AREA] > 50 * blob_area:
            y, x = np.nonzero(labels == k)
            centre = np.array([x.mean(), y.mean()])
            return centre, float(np.percentile(np.hypot(x - centre[0], y - centre[1]), 2))
    return np.array([(w - 1) / 2, (h - 1) / 2]), float("inf")


def _process(folder: Path, layout: PinLayout | None, rows: np.ndarray) -> dict[str, np.ndarray]:
    names, labels, column = read_targets(folder)
    names, labels = [names[i] for i in rows], {k: v[rows] for k, v in labels.items()}
    frames = _read_frames(folder, names)
    _, areas = find_blobs(frames[0])
    blob_area = float(np.median(areas)) if areas.size else 1.0
    centre, rim = _rim(frames, blob_area)
    max_area = 8 * blob_area

    def blobs(frame: np.ndarray, radius: float) -> np.ndarray:
        c, _ = find_blobs(frame, max_area)
        return c[np.hypot(*(c - centre).T) < radius]

    spread = np.linspace(0, len(frames) - 1, min(len(frames), _LAYOUT_FRAMES)).astype(int)
    inside = rim - 1.0
    fitted = PinLayout.fit([blobs(frames[i], inside) for i in spread], initial=layout)
    radius = float(np.hypot(*(fitted.reference - centre).T).max() + 0.6 * fitted.spacing)
    yy, xx = np.mgrid[: frames.shape[1], : frames.shape[2]]
    mask = np.hypot(xx - centre[0], yy - centre[1]) <= radius
    pins = np.empty((len(frames), fitted.n_pins, 2))
    found = np.empty((len(frames), fitted.n_pins), bool)
    for i, f in enumerate(frames):
        pins[i], found[i] = fitted.assign(blobs(f, radius))
    images = np.where(mask, frames, np.uint8(0))
    return {
        "pins": pins,
        "found": found,
        "images": images,
        "mask": mask,
        "reference": fitted.reference,
        "gate": np.array(fitted.gate),
        "column": np.array(column),
        "rows": rows,
        **{"label__" + k: v for k, v in labels.items()},
    }


def _cache_key(folder: Path, layout: PinLayout | None, rows: np.ndarray) -> str:
    h = hashlib.sha256(str(_CACHE_VERSION).encode())
    h.update(np.ascontiguousarray(rows, dtype=np.int64).tobytes())
    h.update(str(folder.resolve()).encode())
    targets = folder / "targets.csv"
    h.update(targets.read_bytes() if targets.is_file() else b"")
    images = _frame_dir(folder)
    stamp = images.stat()
    h.update(f"{stamp.st_mtime_ns}:{len(os.listdir(images))}".encode())
    if layout is not None:
        h.update(np.ascontiguousarray(layout.reference).tobytes())
        h.update(str(layout.gate).encode())
    return h.hexdigest()[:16]


def read_bristol(
    folder: str | os.PathLike,
    layout: PinLayout | None = None,
    cache: str | os.PathLike | bool | None = None,
    rows: slice | np.ndarray | None = None,
) -> BristolRecording:
    """Read a Bristol tactile data set: frames, ``targets.csv`` (poses) and ``meta.json``.

    Each frame is binarised (Otsu), the dome's rim found (a ring lit in
    most frames) and masked off, the pins found as blobs (OpenCV connected
    components) and assigned one to one to a reference layout fitted to the
    frames (:class:`~activetouch.datasets.pin_layout.PinLayout`). The result
    is cached (see :func:`~activetouch.tasks.datasets.cache_dir`), keyed by
    the folder, its ``targets.csv``, its frame folder's time stamp and the
    layout, so a second read takes about a second.

    Parameters
    ----------
    folder : path
        The data set: ``targets.csv`` with a frame column (``sensor_image``
        or ``image_name``), ``pose_1..6`` and ``move_1..6``; the frames in
        ``images/`` (or beside ``targets.csv``); ``meta.json`` (optional).
    layout : PinLayout, optional
        A layout to keep the pins' order of (the training session's, when
        reading a second session of the same sensor); by default the layout
        is fitted afresh.
    cache : path or bool, optional
        Cache directory; ``False`` reads without a cache.
    rows : slice or array of int, optional
        Read only these rows of ``targets.csv`` (e.g. ``slice(0, None, 5)``
        for every fifth tap); all by default.

    Returns
    -------
    BristolRecording
        The taps as a :class:`~activetouch.data.TapDataset` and the masked frames.

    Raises
    ------
    DatasetError
        Naming the file: no ``targets.csv``, a missing column, a missing or
        unreadable frame, an unreadable ``meta.json``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"{folder} is not a folder (a Bristol data set is a folder)")
    meta_path = folder / "meta.json"
    try:
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{meta_path} is not valid JSON: {exc}") from None
    n = len(read_targets(folder)[0])  # a bad folder fails here, before any cache is looked at
    picked = np.arange(n)[rows] if rows is not None else np.arange(n)
    if picked.size == 0:
        raise DatasetError(f"rows {rows!r} select no taps of {folder / 'targets.csv'} ({n} rows)")
    arrays = None
    path = None
    if cache is not False:
        directory = cache_dir(None if cache is None or cache is True else cache)
        path = directory / f"bristol-{_cache_key(folder, layout, picked)}.npz"
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as z:
                    arrays = {k: z[k] for k in z.files}
            except (ValueError, OSError, EOFError):
                path.unlink()  # a corrupt cache entry is rebuilt, never trusted
    if arrays is None:
        arrays = _process(folder, layout, picked)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
            with open(partial, "wb") as fh:
                np.savez(fh, **arrays)  # type: ignore[arg-type]  # numpy's stub reads **kw as allow_pickle
            os.replace(partial, path)
    labels = {k[len("label__") :]: v for k, v in arrays.items() if k.startswith("label__")}
    labels["row"] = arrays["rows"]
    ref = arrays["reference"]
    taps = np.stack([np.broadcast_to(ref, arrays["pins"].shape), arrays["pins"]], axis=1)
    meta = {**meta, "frame_column": str(arrays["column"]), "source": str(folder)}
    return BristolRecording(
        folder=folder,
        dataset=TapDataset(taps, labels, {"format": "Bristol", **meta}),
        images=arrays["images"],
        found=arrays["found"],
        mask=arrays["mask"],
        layout=PinLayout(ref, float(arrays["gate"])),
        meta=meta,
    )
