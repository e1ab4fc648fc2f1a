"""A reference pin layout fitted to unmatched detections, and one-to-one assignment to it."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree


def find_blobs(binary: np.ndarray, max_area: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centroids and areas of the white blobs of a binary frame (OpenCV connected components).

    Parameters
    ----------
    binary : ndarray of uint8, shape (h, w)
        Non-zero where a pixel belongs to a pin.
    max_area : float, optional
        Blobs larger than this (pixels²) are dropped (rim fragments, glare).

    Returns
    -------
    centres : ndarray, shape (k, 2)
        Blob centroids, pixels (x, y).
    areas : ndarray, shape (k,)
        Blob areas, pixels².

    Examples
    --------
    >>> img = np.zeros((20, 20), np.uint8)
    >>> img[4:6, 4:6] = img[10:13, 14:17] = 255
    >>> centres, areas = find_blobs(img)
    >>> centres.tolist(), areas.tolist()
    ([[4.5, 4.5], [15.0, 11.0]], [4, 9])
    """
    _, _, stats, centroids = cv2.connectedComponentsWithStats(
        (np.asarray(binary) > 0).astype(np.uint8), connectivity=8
    )
    areas, centres = stats[1:, cv2.CC_STAT_AREA], centroids[1:]
    if max_area is not None:
        keep = areas <= max_area
        areas, centres = areas[keep], centres[keep]
    return np.asarray(centres, float).reshape(-1, 2), np.asarray(areas)


class PinLayout:
    """The pins' reference positions and a gated one-to-one assignment of detections to them.

    Bristol data sets have no undeformed frame and their detections are not
    matched across frames, so the reference is fitted (:meth:`fit`): the
    median position of each pin over many frames, each frame's blobs
    assigned to the current reference by the Hungarian algorithm
    (:func:`scipy.optimize.linear_sum_assignment`) within a gate. One-to-one
    assignment matters: nearest-neighbour matching lets one blob (often two
    merged pins) claim two pins.

    Parameters
    ----------
    reference : array_like, shape (pins, 2)
        Reference pin positions, pixels (x, y); their order is the pin order.
    gate : float, optional
        Farthest a blob may lie from its pin, pixels; 0.75 of the median
        spacing of neighbouring pins by default.

    Examples
    --------
    >>> layout = PinLayout([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    >>> pins, found = layout.assign([[10.5, 0.0], [0.5, 0.0]])  # pin 1 missing
    >>> pins.tolist(), found.tolist()
    ([[0.5, 0.0], [5.5, 0.0], [10.5, 0.0]], [True, False, True])
    """

    def __init__(self, reference: ArrayLike, gate: float | None = None) -> None:
        ref = np.asarray(reference, dtype=float)
        if ref.ndim != 2 or ref.shape[1] != 2 or ref.shape[0] < 2 or not np.isfinite(ref).all():
            raise ValueError(f"a reference is (pins >= 2, 2) finite pixels, got {ref.shape}")
        self.reference = ref
        dist, idx = cKDTree(ref).query(ref, k=min(7, len(ref)))
        self.spacing = float(np.median(dist[:, 1]))
        self.gate = 0.75 * self.spacing if gate is None else float(gate)
        if not self.gate > 0:
            raise ValueError(f"gate must be > 0 pixels, got {gate}")
        # a lost pin moves with its neighbours: those within 1.5 spacings
        near = dist <= 1.5 * self.spacing
        near[:, 0] = False
        self._neighbours, self._near = idx, near

    @property
    def n_pins(self) -> int:
        """Number of pins."""
        return self.reference.shape[0]

    def match(self, points: ArrayLike) -> np.ndarray:
        """Index of the blob assigned to each pin, -1 where none lies within the gate, (pins,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.full(self.n_pins, -1, dtype=np.intp)
        if len(pts) == 0:
            return out
        cost = ((self.reference[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
        far = cost > self.gate**2
        cost[far] = 1e6 * (1.0 + self.gate**2)  # worse than any gated pair: only used if forced
        rows, cols = linear_sum_assignment(cost)
        ok = ~far[rows, cols]
        out[rows[ok]] = cols[ok]
        return out

    def assign(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Each pin's position in a frame from its unmatched blobs.

        Parameters
        ----------
        points : array_like, shape (k, 2)
            Blob centres of one frame, pixels.

        Returns
        -------
        pins : ndarray, shape (pins, 2)
            The assigned blob of each pin; a pin without one moves by the mean
            displacement of its found neighbours (or stays at its reference).
        found : ndarray of bool, shape (pins,)
            Whether a blob was assigned.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        j = self.match(pts)
        found = j >= 0
        d = np.zeros_like(self.reference)
        d[found] = pts[j[found]] - self.reference[found]
        lost = np.flatnonzero(~found)
        if lost.size:
            nb, ok = self._neighbours[lost], self._near[lost] & found[self._neighbours[lost]]
            count = ok.sum(1, keepdims=True)
            total = (d[nb] * ok[..., None]).sum(1)
            d[lost] = np.where(count > 0, total / np.maximum(count, 1), 0.0)
        return self.reference + d, found

    @classmethod
    def fit(
        cls,
        detections: Sequence[np.ndarray],
        initial: PinLayout | None = None,
        rounds: int = 3,
        min_found: float = 0.5,
    ) -> PinLayout:
        """A robust reference: each pin's median position over the frames' assigned blobs.

        Parameters
        ----------
        detections : sequence of ndarray, shape (k_i, 2)
            Blob centres of many frames (a few hundred suffice).
        initial : PinLayout, optional
            Start from this layout and keep its pins and order (a second
            session of the same sensor, fitted to the first one's pins); it
            is shifted by the median offset of the frames' blobs first. By
            default the frame with the most common blob count starts, and
            pins found in fewer than ``min_found`` of the frames are dropped.
        rounds : int
            Assign-and-median rounds.
        min_found : float
            See ``initial``.
        """
        dets = [np.asarray(p, dtype=float).reshape(-1, 2) for p in detections]
        if not dets:
            raise ValueError("fitting a pin layout needs at least one frame's detections")
        if initial is None:
            counts = np.array([len(p) for p in dets])
            values, freq = np.unique(counts, return_counts=True)
            start = dets[int(np.flatnonzero(counts == values[np.argmax(freq)])[0])]
            layout = cls(start)
        else:
            ref = initial.reference
            shift = np.median(
                np.concatenate([p[cKDTree(p).query(ref)[1]] - ref for p in dets if len(p)]), axis=0
            )
            layout = cls(ref + shift, initial.gate)
        for _ in range(int(rounds)):
            pos = np.full((len(dets), layout.n_pins, 2), np.nan)
            for i, p in enumerate(dets):
                j = layout.match(p)
                pos[i, j >= 0] = p[j[j >= 0]]
            seen = np.isfinite(pos[..., 0]).mean(axis=0)
            if initial is None:
                keep = seen >= min_found
            else:
                keep = np.ones(layout.n_pins, bool)
            ref = layout.reference.copy()
            ok = keep & (seen > 0)
            ref[ok] = np.nanmedian(pos[:, ok], axis=0)
            layout = cls(ref[keep], None if initial is None else initial.gate)
        return layout
