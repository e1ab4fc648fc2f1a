"""Tactile data sets of the field, read into the project's :class:`~activetouch.data.TapDataset`.

- :mod:`~activetouch.datasets.bristol`: the Bristol tactile data sets (a folder
  of frames, ``targets.csv`` and ``meta.json``), pins found and matched to a
  reference layout (:mod:`~activetouch.datasets.pin_layout`), cached on disk.
- :mod:`~activetouch.datasets.features`: pluggable tap features of a recording
  (matched pin displacements, masked downsampled images, PCA).
"""

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from activetouch.datasets.bristol import BristolRecording, read_bristol
    from activetouch.datasets.features import ImageFeatures, PinDisplacements, TapFeatures
    from activetouch.datasets.pin_layout import PinLayout

# Reading frames needs OpenCV; a task that only imports the pose helpers
# (activetouch.datasets.pose_error) must not load it, so names load on first use.
_LAZY = {
    "BristolRecording": "bristol",
    "read_bristol": "bristol",
    "ImageFeatures": "features",
    "PinDisplacements": "features",
    "TapFeatures": "features",
    "PinLayout": "pin_layout",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(f"activetouch.datasets.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BristolRecording",
    "ImageFeatures",
    "PinDisplacements",
    "PinLayout",
    "TapFeatures",
    "read_bristol",
]
