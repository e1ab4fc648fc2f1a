"""Tactile data sets of the field, read into the project's :class:`~activetouch.data.TapDataset`.

- :mod:`~activetouch.datasets.bristol`: the Bristol tactile data sets (a folder
  of frames, ``targets.csv`` and ``meta.json``), pins found and matched to a
  reference layout (:mod:`~activetouch.datasets.pin_layout`), cached on disk.
- :mod:`~activetouch.datasets.features`: pluggable tap features of a recording
  (matched pin displacements, masked downsampled images, PCA).
"""

from activetouch.datasets.bristol import BristolRecording, read_bristol
from activetouch.datasets.features import ImageFeatures, PinDisplacements, TapFeatures
from activetouch.datasets.pin_layout import PinLayout

__all__ = [
    "BristolRecording",
    "ImageFeatures",
    "PinDisplacements",
    "PinLayout",
    "TapFeatures",
    "read_bristol",
]
