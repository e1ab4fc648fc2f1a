"""Pluggable tap features of a recording: matched pin displacements or masked images, with PCA."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from activetouch.datasets.bristol import BristolRecording


class TapFeatures(ABC):
    """Turns a recording's taps into feature vectors: fitted on training taps, then applied.

    A subclass says what the raw vector of a tap is (:meth:`raw`); the base
    class optionally projects it on its first ``components`` principal
    components, fitted on the training recording (numpy SVD), so that the
    training and test sessions share one projection.

    Parameters
    ----------
    components : int, optional
        Principal components kept; ``None`` keeps the raw vector.
    """

    def __init__(self, components: int | None = None) -> None:
        if components is not None and int(components) < 1:
            raise ValueError(f"components must be >= 1 or None, got {components}")
        self.components = None if components is None else int(components)
        self.mean_: np.ndarray | None = None
        self.basis_: np.ndarray | None = None

    @abstractmethod
    def raw(self, recording: BristolRecording) -> np.ndarray:
        """The unprojected feature vector of every tap, shape (n, d)."""

    def fit(self, recording: BristolRecording) -> TapFeatures:
        """Fit the projection on a (training) recording; returns ``self``."""
        x = self.raw(recording)
        self.mean_ = x.mean(axis=0)
        if self.components is not None:
            k = min(self.components, *x.shape)
            _, _, vt = np.linalg.svd(x - self.mean_, full_matrices=False)
            self.basis_ = vt[:k].T
        return self

    def transform(self, recording: BristolRecording) -> np.ndarray:
        """Features of every tap of a recording, shape (n, components or d)."""
        if self.mean_ is None:
            raise RuntimeError(f"{type(self).__name__} is not fitted; call fit(train) first")
        x = self.raw(recording)
        if x.shape[1] != self.mean_.shape[0]:
            raise ValueError(
                f"{recording.folder} gives {x.shape[1]} raw features; the projection was fitted "
                f"on {self.mean_.shape[0]} (another sensor? refit on its training taps)"
            )
        return x if self.basis_ is None else (x - self.mean_) @ self.basis_

    def fit_transform(self, recording: BristolRecording) -> np.ndarray:
        """:meth:`fit` then :meth:`transform` on the same recording."""
        return self.fit(recording).transform(recording)


class PinDisplacements(TapFeatures):
    """Each pin's displacement from the reference layout, pixels: ``x0, y0, x1, y1, ...``.

    Examples
    --------
    >>> PinDisplacements(components=20).components
    20
    """

    def raw(self, recording: BristolRecording) -> np.ndarray:
        d = recording.dataset.displacements()[:, -1]
        return d.reshape(len(d), -1)


class ImageFeatures(TapFeatures):
    """The rim-masked frame, shrunk to ``size`` x ``size`` (area averaging), grey levels 0-1.

    Parameters
    ----------
    size : int
        Side of the shrunk image, pixels.
    components : int, optional
        Principal components kept (100 for the image-PCA baseline).

    Examples
    --------
    >>> ImageFeatures(32, components=100).size
    32
    """

    def __init__(self, size: int = 32, components: int | None = None) -> None:
        super().__init__(components)
        if int(size) < 2:
            raise ValueError(f"size must be >= 2 pixels, got {size}")
        self.size = int(size)

    def raw(self, recording: BristolRecording) -> np.ndarray:
        import cv2  # only image features need OpenCV

        s = self.size
        out = np.empty((len(recording.images), s * s))
        for i, img in enumerate(recording.images):
            out[i] = cv2.resize(img, (s, s), interpolation=cv2.INTER_AREA).reshape(-1) / 255.0
        return out
