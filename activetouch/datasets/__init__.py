"""Tactile data sets of the field, read into the project's :class:`~activetouch.data.TapDataset`.

- :mod:`~activetouch.datasets.bristol`: the Bristol tactile data sets (a folder
  of frames, ``targets.csv`` and ``meta.json``), pins found and matched to a
  reference layout (:mod:`~activetouch.datasets.pin_layout`), cached on disk.
- :mod:`~activetouch.datasets.features`: pluggable tap features of a recording
  (matched pin displacements, masked downsampled images, PCA).
"""

from typing import TYPE_CHECKING

from activetouch.lazy_import import lazy_attributes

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


__getattr__ = lazy_attributes(__name__, _LAZY)


__all__ = [
    "BristolRecording",
    "ImageFeatures",
    "PinDisplacements",
    "PinLayout",
    "TapFeatures",
    "read_bristol",
]
