"""Tap datasets: recorded or simulated taps with their labels, on disk as ``.npz``."""

from __future__ import annotations

import json
import warnings
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.errors import ActiveTouchError

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`TapDataset.save`."""

_TAPS, _META, _LABEL = "taps", "metadata", "label__"


class DatasetError(ActiveTouchError, ValueError):
    """A dataset file or array is missing, corrupt, or not what was expected."""


class TapDataset:
    """Taps with per-tap labels and dataset metadata.

    Parameters
    ----------
    taps : array_like, shape (n, frames, pins, 2)
        Pin positions of every frame of every tap, camera pixels (x, y): the
        BRL ``tacData`` layout with a leading tap axis.
    labels : mapping of str to array_like, optional
        One ``(n,)`` array per label, e.g. ``"object"`` (class id),
        ``"position"`` (mm), ``"angle"`` (degrees).
    metadata : mapping, optional
        JSON-serialisable description (sensor, protocol, units, ...). The
        format version is added on save.

    Examples
    --------
    >>> ds = TapDataset(np.zeros((2, 15, 127, 2)), {"object": [0, 1]}, {"sensor": "sim"})
    >>> len(ds), ds.frames, ds.pins, ds.mean_displacement().shape
    (2, 15, 127, (2, 254))
    """

    def __init__(
        self,
        taps: ArrayLike,
        labels: Mapping[str, ArrayLike] | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        t = np.asarray(taps, dtype=float)
        if t.ndim != 4 or t.shape[-1] != 2:
            raise DatasetError(f"taps must have shape (n, frames, pins, 2); got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise DatasetError("taps contain NaN or infinite pin positions")
        self.taps = t
        self.labels: dict[str, np.ndarray] = {}
        for name, values in (labels or {}).items():
            v = np.asarray(values)
            if v.shape != (t.shape[0],):
                raise DatasetError(
                    f"label {name!r} has shape {v.shape}; expected ({t.shape[0]},), one per tap"
                )
            if v.dtype.kind not in "biuf":
                raise DatasetError(f"label {name!r} must be numeric, got dtype {v.dtype}")
            self.labels[str(name)] = v
        meta = dict(metadata or {})
        try:
            json.dumps(meta)
        except TypeError as exc:
            raise DatasetError(f"metadata must be JSON-serialisable: {exc}") from None
        self.metadata = meta

    # -- structure ---------------------------------------------------------
    def __len__(self) -> int:
        return self.taps.shape[0]

    @property
    def frames(self) -> int:
        """Frames per tap."""
        return self.taps.shape[1]

    @property
    def pins(self) -> int:
        """Pins per frame."""
        return self.taps.shape[2]

    def label(self, name: str) -> np.ndarray:
        """The ``(n,)`` values of one label; ``KeyError`` naming the labels there are."""
        try:
            return self.labels[name]
        except KeyError:
            raise KeyError(f"dataset has no label {name!r}; it has {sorted(self.labels)}") from None

    def subset(self, index: ArrayLike) -> TapDataset:
        """The taps selected by a boolean mask or an index array."""
        idx = np.asarray(index)
        return TapDataset(
            self.taps[idx], {k: v[idx] for k, v in self.labels.items()}, self.metadata
        )

    @staticmethod
    def concatenate(parts: Sequence[TapDataset]) -> TapDataset:
        """Join datasets with the same tap shape and label names (metadata of the first)."""
        if not parts:
            raise DatasetError("nothing to concatenate")
        names = set(parts[0].labels)
        for p in parts[1:]:
            if set(p.labels) != names or p.taps.shape[1:] != parts[0].taps.shape[1:]:
                raise DatasetError("datasets differ in tap shape or label names")
        return TapDataset(
            np.concatenate([p.taps for p in parts]),
            {k: np.concatenate([p.labels[k] for p in parts]) for k in parts[0].labels},
            parts[0].metadata,
        )

    # -- features ----------------------------------------------------------
    def displacements(self) -> np.ndarray:
        """Pin displacements from each tap's first frame, pixels, shape (n, frames, pins, 2)."""
        return self.taps - self.taps[:, :1]

    def mean_displacement(self) -> np.ndarray:
        """Per-tap mean displacement over frames (appendix B), shape (n, 2 * pins).

        Values are ordered pin by pin: ``x0, y0, x1, y1, ...`` (pixels).
        """
        return self.displacements().mean(axis=1).reshape(len(self), -1)

    def select_frames(self, frames: ArrayLike) -> TapDataset:
        """A dataset of the chosen frames of every tap (e.g. the middle frames)."""
        f = np.asarray(frames, dtype=np.intp).reshape(-1)
        if f.size == 0 or f.min() < -self.frames or f.max() >= self.frames:
            raise DatasetError(f"frames {f.tolist()} are outside 0..{self.frames - 1}")
        return TapDataset(self.taps[:, f], self.labels, self.metadata)

    # -- files -------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the dataset to an ``.npz`` file (no pickles); returns the path written."""
        path = Path(path)
        meta = {**self.metadata, "format_version": FORMAT_VERSION}
        arrays = {_TAPS: self.taps, _META: np.array(json.dumps(meta))}
        arrays.update({_LABEL + k: v for k, v in self.labels.items()})
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> TapDataset:
        """Read a dataset written by :meth:`save`; :class:`DatasetError` if it is unusable."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no tap dataset at {path}")
        _check_npz(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                names = set(z.files)
                if _TAPS not in names or _META not in names:
                    raise DatasetError(
                        f"{path} is not a tap dataset: it lacks the {_TAPS!r}/{_META!r} arrays"
                    )
                meta = json.loads(str(z[_META]))
                version = meta.get("format_version")
                if version != FORMAT_VERSION:
                    raise DatasetError(
                        f"{path} has format version {version}; this library reads {FORMAT_VERSION}"
                    )
                taps = z[_TAPS]
                labels = {n[len(_LABEL) :]: z[n] for n in names if n.startswith(_LABEL)}
        except DatasetError:
            raise
        except ValueError as exc:
            if "pickle" in str(exc).lower():
                raise DatasetError(
                    f"{path} holds pickled objects, which are never loaded (allow_pickle=False)"
                ) from None
            raise DatasetError(f"{path} is corrupt: {exc}") from None
        except (zipfile.BadZipFile, EOFError, OSError, KeyError, json.JSONDecodeError) as exc:
            raise DatasetError(f"{path} is truncated or corrupt: {exc}") from None
        meta.pop("format_version")
        return cls(taps, labels, meta)

    @classmethod
    def from_mat(
        cls,
        path: str | Path,
        variable: str = "tacData",
        labels: Mapping[str, ArrayLike] | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> TapDataset:
        """Import a BRL MATLAB recording (``tacData``-style ``(frames, pins, 2)`` arrays).

        Accepts one tap ``(frames, pins, 2)``, a stack ``(n, frames, pins, 2)``,
        or a MATLAB cell array of equally shaped taps.

        Examples
        --------
        >>> ds = TapDataset.from_mat("../shared/data/real-tactip/abb_tactip_single_tap.mat")
        >>> ds.taps.shape
        (1, 15, 126, 2)
        """
        import scipy.io

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no MATLAB file at {path}")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # BRL files repeat a variable named "None"
                mat = scipy.io.loadmat(path, squeeze_me=False)
        except (ValueError, TypeError, OSError, NotImplementedError) as exc:
            raise DatasetError(f"{path} is not a readable MATLAB v5 file: {exc}") from None
        if variable not in mat:
            found = sorted(k for k in mat if not k.startswith("__"))
            raise DatasetError(f"{path} has no variable {variable!r}; it has {found}")
        data = mat[variable]
        if data.dtype == object:
            cells = [np.asarray(c, dtype=float) for c in data.ravel()]
            if not cells or any(c.shape != cells[0].shape for c in cells):
                raise DatasetError(f"{variable!r} cells must be equally shaped taps")
            data = np.stack(cells)
        data = np.asarray(data, dtype=float)
        if data.ndim == 3:
            data = data[None]
        if data.ndim != 4 or data.shape[-1] != 2:
            raise DatasetError(
                f"{variable!r} has shape {data.shape}; expected (frames, pins, 2) taps"
            )
        meta = {"source": str(path.name), "format": "BRL tacData", "units": "pixels"}
        meta.update(metadata or {})
        return cls(data, labels, meta)

    def __repr__(self) -> str:
        return (
            f"TapDataset({len(self)} taps x {self.frames} frames x {self.pins} pins, "
            f"labels={sorted(self.labels)})"
        )


def _check_npz(path: Path) -> None:
    """Refuse a file that is not a ``.npz`` archive, saying what it looks like instead."""
    with open(path, "rb") as fh:
        head = fh.read(128)
    if head.startswith(b"PK"):
        return
    if head.startswith(b"MATLAB") or head.startswith(b"\x89HDF"):
        raise DatasetError(
            f"{path} is a MATLAB file, not a tap dataset (.npz): import it with "
            "TapDataset.from_mat and save it as .npz"
        )
    raise DatasetError(f"{path} is not a tap dataset: not a .npz archive")
