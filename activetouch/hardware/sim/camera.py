"""A simulated TacTip camera: frames of the simulated tip at a live robot pose."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.robot import as_pose
from activetouch.hardware.sim.render import render_frame
from activetouch.hardware.sim.tactip import SimulatedTacTip


class SimulatedCamera:
    """A frame source like :class:`cv2.VideoCapture` that films a :class:`SimulatedTacTip`.

    Each :meth:`read` waits for the next frame time at ``fps`` (as a camera
    blocks until its next frame), asks ``pose`` where the tip is now, and
    renders the pins there. The pose *is* the pressed pose: the tip's pole is
    at its ``z``, so the press depth is how far that is below the scene's
    surface, which :meth:`SimulatedTacTip.displacements` (``depth=0`` below
    the pose) turns into pin displacements; per-frame pin jitter
    (``tactip.jitter_px``) is added and the frame rendered by
    :func:`~activetouch.hardware.sim.render_frame`.

    Parameters
    ----------
    tactip : SimulatedTacTip
        The tip model (its scene, pin layout and image size).
    pose : callable
        ``pose() -> (x, y, z, rx, ry, rz)``: the tip's live work-frame pose,
        for example ``lambda: controller.work_pose(work_frame)`` of a
        :class:`~activetouch.hardware.sim.SimulatedAbbController`.
    fps : float
        Frame rate, frames per real second.
    rng : numpy.random.Generator or int
        Source of jitter and pixel noise.
    **render_options
        Passed to :func:`~activetouch.hardware.sim.render_frame` (``pin_radius``, ``noise``...).

    Examples
    --------
    >>> from activetouch.hardware.sim import FlatSurface
    >>> tip = SimulatedTacTip(FlatSurface(0.0), rng=0)
    >>> camera = SimulatedCamera(tip, lambda: [0, 0, -2.0, 0, 0, 0], fps=1000)
    >>> ok, frame = camera.read()
    >>> ok, frame.shape, camera.get(cv2.CAP_PROP_FRAME_WIDTH)
    (True, (480, 640), 640.0)
    """

    def __init__(
        self,
        tactip: SimulatedTacTip,
        pose: Callable[[], ArrayLike],
        fps: float = 30.0,
        rng: np.random.Generator | int = 0,
        **render_options: Any,
    ) -> None:
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, got {fps}")
        self.tactip, self.pose, self.fps = tactip, pose, float(fps)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.render_options = render_options
        self.exposure = 0.0
        self._next = time.monotonic()
        self._frame_time: float | None = None
        self._open = True

    def pins_at(self, pose: ArrayLike) -> np.ndarray:
        """Noise-free pin positions with the tip at ``pose``, ``(pins, 2)`` pixels."""
        p = as_pose(pose)
        return self.tactip.rest + self.tactip.displacements(p[None, :], 0.0)[0]

    def read(self) -> tuple[bool, np.ndarray | None]:
        """Wait for the next frame time; ``(True, grey frame)``, ``(False, None)`` once released."""
        if not self._open:
            return False, None
        now = time.monotonic()
        if now < self._next:
            time.sleep(self._next - now)
        self._next = max(self._next, now) + 1.0 / self.fps
        # the moment the frame shows: rendering it takes a while, longer on a loaded machine
        self._frame_time = time.monotonic()
        pins = self.pins_at(self.pose())
        pins = pins + self.rng.normal(0.0, self.tactip.jitter_px, pins.shape)
        size = self.tactip.geometry.image_size
        return True, render_frame(pins, self.rng, image_size=size, **self.render_options)

    def frame_time(self) -> float | None:
        """When the last frame read was taken (:func:`time.monotonic`), None before the first.

        :class:`~activetouch.hardware.TacTipCamera` stamps frames with it, so a
        frame's time is when the tip was where it shows, however long rendering took.
        """
        return self._frame_time

    def isOpened(self) -> bool:
        """Whether :meth:`release` has not been called."""
        return self._open

    def release(self) -> None:
        """Stop delivering frames."""
        self._open = False

    def get(self, prop: int) -> float:
        """Frame width, height, fps or exposure; 0 for anything else (as OpenCV does)."""
        width, height = self.tactip.geometry.image_size
        values = {
            cv2.CAP_PROP_FRAME_WIDTH: width,
            cv2.CAP_PROP_FRAME_HEIGHT: height,
            cv2.CAP_PROP_FPS: self.fps,
            cv2.CAP_PROP_EXPOSURE: self.exposure,
        }
        return float(values.get(prop, 0.0))

    def set(self, prop: int, value: float) -> bool:
        """Accept the fps, the exposure (no effect) and the frame size it already has."""
        if prop == cv2.CAP_PROP_FPS and value > 0:
            self.fps = float(value)
            return True
        if prop == cv2.CAP_PROP_EXPOSURE:
            self.exposure = float(value)
            return True
        if prop in (cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT):
            return self.get(prop) == float(value)
        return False
