"""The TacTip camera as a :class:`TactileSensor`: frames from OpenCV, pins detected and tracked."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.frame_processing import FrameProcessor
from activetouch.hardware.pin_detection import PinDetector
from activetouch.hardware.pin_tracking import PinTracker
from activetouch.hardware.robot import Robot, as_pose
from activetouch.hardware.sensor import TactileSensor, pressed_pose


class CameraError(RuntimeError):
    """The camera could not be opened or configured, or stopped delivering frames."""


class FrameSource(Protocol):
    """What :class:`TacTipCamera` reads: the part of :class:`cv2.VideoCapture` it uses."""

    def read(self) -> tuple[bool, Any]: ...

    def release(self) -> None: ...

    def set(self, prop: int, value: float) -> bool: ...

    def get(self, prop: int) -> float: ...


@dataclass(frozen=True)
class TapCapture:
    """Everything a tap recorded, before resampling to a fixed number of frames.

    Attributes
    ----------
    times : ndarray, shape (m,)
        When each frame was taken (a source with a ``frame_time()`` method says,
        as :class:`~activetouch.hardware.sim.SimulatedCamera` does) or else
        arrived, seconds on :func:`time.monotonic`.
    pins : ndarray, shape (m, pins, 2)
        Tracked pin positions in every captured frame, pixels.
    found : ndarray of bool, shape (m, pins)
        Whether each pin was detected in each frame (a lost pin keeps its last position).
    start, end : float
        When the press began and the release ended (:func:`time.monotonic`).
    """

    times: np.ndarray
    pins: np.ndarray
    found: np.ndarray
    start: float
    end: float

    @property
    def lost_per_frame(self) -> np.ndarray:
        """Pins lost in each captured frame, shape (m,)."""
        return (~self.found).sum(axis=1)

    @property
    def lost_pins(self) -> int:
        """Pins lost in at least one frame of the tap."""
        return int((~self.found).any(axis=0).sum())


def resample(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values`` (m, ...) sampled at ``times`` (m,) to times ``at``.

    Times outside the samples take the first or last value.

    Examples
    --------
    >>> resample(np.array([0.0, 1.0]), np.array([[0.0], [10.0]]), np.array([-1, 0.25, 2])).ravel()
    array([ 0. ,  2.5, 10. ])
    """
    hi = np.clip(np.searchsorted(times, at, side="right"), 1, len(times) - 1)
    lo = hi - 1
    span = times[hi] - times[lo]
    w = np.clip(np.divide(at - times[lo], span, out=np.zeros_like(at), where=span > 0), 0, 1)
    w = w.reshape(-1, *([1] * (values.ndim - 1)))
    return (1 - w) * values[lo] + w * values[hi]


class _Recorder:
    """Reads frames on a thread, timestamped, from ``start`` until ``stop``."""

    def __init__(self, source: FrameSource, timeout: float) -> None:
        self.source, self.timeout = source, timeout
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []
        self.error: str | None = None
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tactip-capture", daemon=True)

    def _run(self) -> None:
        # a source that knows when its frame was taken says so; otherwise: when it arrived
        frame_time = getattr(self.source, "frame_time", None)
        while not self._stop.is_set():
            try:
                ok, frame = self.source.read()
                problem = None if ok and frame is not None else "the camera returned no frame"
            except Exception as exc:  # reported to the tap, which raises CameraError
                problem = f"reading the camera raised {exc!r}"
            taken = frame_time() if callable(frame_time) and problem is None else None
            stamp = time.monotonic() if taken is None else float(taken)
            with self._cond:
                if problem is not None:
                    self.error = problem
                    self._cond.notify_all()
                    return
                self.frames.append(frame)
                self.times.append(stamp)
                self._cond.notify_all()

    def __enter__(self) -> _Recorder:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def wait_for_frame_after(self, moment: float) -> None:
        """Block until a frame has arrived after ``moment``, or raise CameraError."""
        with self._cond:
            ok = self._cond.wait_for(
                lambda: self.error is not None or (self.times and self.times[-1] > moment),
                timeout=self.timeout,
            )
            if self.error is not None:
                raise CameraError(f"capture failed during a tap: {self.error}")
            if not ok:
                raise CameraError(f"no camera frame arrived within {self.timeout:g} s during a tap")


class TacTipCamera(TactileSensor):
    """A TacTip read through its camera: frames -> preprocessing -> pin detection -> tracking.

    A tap (:meth:`tap`) moves to ``pose``, starts recording frames on a
    thread, presses ``depth`` mm down and back through the robot's
    limit-checked :meth:`~activetouch.hardware.robot.Robot.move_linear`, and
    stops once a frame has arrived after the release. Pins are tracked in
    every captured frame from the reference order, then resampled linearly
    in time to ``frames`` frames evenly spaced from the start of the press to
    the end of the release, so taps stack into arrays like the BRL
    ``tacData`` (15 frames by default). :attr:`last_capture` holds the raw
    capture, lost pins included.

    Frames are timestamped when they arrive, or when they were taken if the
    source has a ``frame_time()`` method returning that moment
    (:func:`time.monotonic` seconds); a real camera's own latency (often a
    frame or two) is not corrected for.

    Parameters
    ----------
    source : int, str, os.PathLike or FrameSource
        A camera device index or a video file (opened with
        :class:`cv2.VideoCapture`), or any object with ``read() -> (ok,
        frame)``, ``release()``, ``set(prop, value)`` and ``get(prop)``.
    frame_size : (int, int), optional
        ``(width, height)`` to ask the camera for; an error if it does not comply.
    exposure : float, optional
        ``cv2.CAP_PROP_EXPOSURE`` value (driver units; the BRL rigs use -7).
    warmup : int, optional
        Frames read and discarded on opening, while exposure settles; 10 for a
        device index, 0 for files and frame sources by default.
    processor : FrameProcessor, optional
        Preprocessing (crop, threshold, mask); greyscale only by default.
    detector : PinDetector, optional
        Pin detection; :class:`PinDetector` defaults by default.
    reference : array_like, shape (pins, 2), optional
        Rest positions of the pins, in the order every tap reports them. If
        omitted, :meth:`calibrate` (or the first tap) detects them.
    max_distance : float, optional
        The tracker's largest pin move between frames, pixels.
    frames : int
        Frames per tap after resampling.
    frame_timeout : float
        Longest wait for a frame, seconds.

    Examples
    --------
    A tap recorded as a video file, read back and tracked:

    >>> import tempfile, pathlib
    >>> from activetouch.hardware.sim import Disk, SimulatedTacTip, render_tap
    >>> tip = SimulatedTacTip(Disk(54.0, centre=(-54.0, 0.0)), rng=0)
    >>> truth = tip.taps_at([[0, 0, 0, 0, 0, 0]], depth=5.0)[0]
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tap.avi"
    >>> video = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 30, (640, 480), False)
    >>> for frame in render_tap(truth, np.random.default_rng(1)):
    ...     _ = video.write(frame)
    >>> video.release()
    >>> with TacTipCamera(path, reference=tip.rest) as camera:
    ...     pins, found = camera.track(camera.read_all())
    >>> pins.shape, bool(found.all()), bool(np.sqrt(np.mean((pins - truth) ** 2)) < 0.5)
    ((15, 127, 2), True, True)
    """

    def __init__(
        self,
        source: int | str | os.PathLike | FrameSource = 0,
        *,
        frame_size: tuple[int, int] | None = None,
        exposure: float | None = None,
        warmup: int | None = None,
        processor: FrameProcessor | None = None,
        detector: PinDetector | None = None,
        reference: ArrayLike | None = None,
        max_distance: float | None = None,
        frames: int = 15,
        frame_timeout: float = 2.0,
    ) -> None:
        if int(frames) < 2:
            raise ValueError(f"a tap needs at least 2 frames, got {frames}")
        if not frame_timeout > 0:
            raise ValueError(f"frame_timeout must be > 0 seconds, got {frame_timeout}")
        self.n_frames = int(frames)
        self.frame_timeout = float(frame_timeout)
        self.processor = processor or FrameProcessor()
        self.detector = detector or PinDetector()
        self.max_distance = max_distance
        self.last_capture: TapCapture | None = None
        self.tracker: PinTracker | None = None
        self._source = self._open(source)
        try:
            self._configure(frame_size, exposure)
            n_warm = (10 if isinstance(source, int) else 0) if warmup is None else int(warmup)
            for _ in range(n_warm):
                self.read()
        except BaseException:
            self.close()
            raise
        if reference is not None:
            self.calibrate(reference)

    @staticmethod
    def _open(source: int | str | os.PathLike | FrameSource) -> FrameSource:
        if isinstance(source, (int, str, os.PathLike)):
            name = os.fspath(source) if not isinstance(source, int) else source
            if isinstance(name, str) and "://" not in name and not os.path.exists(name):
                raise CameraError(f"no video file at {name}")
            cap = cv2.VideoCapture(name)
            if not cap.isOpened():
                cap.release()
                raise CameraError(f"OpenCV could not open the camera or video {source!r}")
            return cap
        for method in ("read", "release", "set", "get"):
            if not callable(getattr(source, method, None)):
                raise TypeError(f"a frame source needs a {method}() method, like cv2.VideoCapture")
        return source

    def _configure(self, frame_size: tuple[int, int] | None, exposure: float | None) -> None:
        if frame_size is not None:
            w, h = int(frame_size[0]), int(frame_size[1])
            self._source.set(cv2.CAP_PROP_FRAME_WIDTH, w)
            self._source.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
            got = (
                int(self._source.get(cv2.CAP_PROP_FRAME_WIDTH)),
                int(self._source.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            )
            if got != (w, h):
                raise CameraError(
                    f"asked the camera for {w}x{h} frames, it gives {got[0]}x{got[1]}"
                )
        if exposure is not None and not self._source.set(cv2.CAP_PROP_EXPOSURE, float(exposure)):
            raise CameraError(f"the camera refused exposure {exposure}")

    def close(self) -> None:
        """Release the camera. Idempotent."""
        source, self._source = getattr(self, "_source", None), None
        if source is not None:
            source.release()

    # -- frames and pins ---------------------------------------------------------------------

    def _live_source(self) -> FrameSource:
        if self._source is None:
            raise CameraError("the camera has been closed")
        return self._source

    def read(self) -> np.ndarray:
        """The next frame, preprocessed (grey uint8, cropped)."""
        ok, frame = self._live_source().read()
        if not ok or frame is None:
            raise CameraError("the camera returned no frame (end of video or device lost)")
        return self.processor(frame)

    def read_all(self) -> list[np.ndarray]:
        """Every remaining frame, preprocessed (for a video file)."""
        out = []
        source = self._live_source()
        while True:
            ok, frame = source.read()
            if not ok or frame is None:
                return out
            out.append(self.processor(frame))

    def detect(self, frame: ArrayLike | None = None) -> np.ndarray:
        """Pins in ``frame`` (preprocessed), or in the next frame, ``(n, 2)`` pixels, untracked."""
        return self.detector.detect(self.read() if frame is None else frame)

    def calibrate(self, reference: ArrayLike | None = None) -> np.ndarray:
        """Set the reference pins (given, or detected in the next frame with the tip at rest).

        Returns the reference, ``(pins, 2)`` pixels; detected pins are ordered by x then y.
        """
        ref = self.detect() if reference is None else np.asarray(reference, dtype=float)
        self.tracker = PinTracker(ref, self.max_distance)
        return self.tracker.reference.copy()

    @property
    def reference(self) -> np.ndarray | None:
        """Reference pin positions, ``(pins, 2)``, or None before calibration."""
        return None if self.tracker is None else self.tracker.reference.copy()

    def track(self, frames: Iterable[ArrayLike]) -> tuple[np.ndarray, np.ndarray]:
        """Track the pins through preprocessed frames, starting from the reference positions.

        Calibrates on the first frame if there is no reference yet.

        Returns
        -------
        pins : ndarray, shape (m, pins, 2)
            Positions, pixels (a lost pin keeps its last position).
        found : ndarray of bool, shape (m, pins)
        """
        frames = list(frames)
        if not frames:
            raise ValueError("track needs at least one frame")
        if self.tracker is None:
            self.calibrate(self.detector.detect(frames[0]))
        assert self.tracker is not None
        self.tracker.reset()
        pins, found = zip(
            *(self.tracker.update(self.detector.detect(f)) for f in frames), strict=True
        )
        return np.stack(pins), np.stack(found)

    # -- taps --------------------------------------------------------------------------------

    def tap(self, robot: Robot, pose: ArrayLike, depth: float) -> np.ndarray:
        """Press ``depth`` mm down from ``pose`` and back, recording; ``(frames, pins, 2)`` px.

        The press and release are checked against the robot's limits before
        the robot moves at all.
        """
        target = as_pose(pose)
        bottom = pressed_pose(target, depth)
        robot.limits.check_move(target, bottom)
        robot.move_linear(target)
        with _Recorder(self._live_source(), self.frame_timeout) as rec:
            rec.wait_for_frame_after(-np.inf)
            start = time.monotonic()
            robot.move_linear(bottom)
            robot.move_linear(target)
            end = time.monotonic()
            rec.wait_for_frame_after(end)
        times = np.array(rec.times)
        pins, found = self.track(self.processor(f) for f in rec.frames)
        self.last_capture = TapCapture(times, pins, found, start, end)
        return resample(times, pins, np.linspace(start, end, self.n_frames))
