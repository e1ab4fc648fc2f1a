"""A physically motivated simulation of a TacTip pressed onto an object surface."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.robot import Robot, as_pose
from activetouch.hardware.sensor import TactileSensor, pressed_pose
from activetouch.hardware.sim.scene import Surface


@dataclass(frozen=True)
class TacTipGeometry:
    """Pin layout and imaging of a simulated TacTip.

    The pins sit in concentric rings on the inside of a hemispherical tip:
    ring ``k`` (``0..rings``) holds ``6k`` pins (one at the pole) at polar
    angle ``k / rings * pin_angle``, so 6 rings give the 127 pins of the
    standard TacTip. The camera looks up the tip's axis and images a pin at
    tip-plane point ``(u, v)`` (mm, sensor frame) at pixel
    ``centre_px + (scale_x u, -scale_y v)``; the scales put the outer ring at
    ``radius_px``, which reproduces the elliptical 355 x 308 px pin field of
    the real BRL recording in a 640 x 480 frame.

    Parameters
    ----------
    tip_radius : float
        Radius of the hemispherical tip, mm.
    rings : int
        Number of pin rings around the central pin.
    pin_angle : float
        Polar angle of the outermost ring, degrees.
    image_size : (int, int)
        Camera frame (width, height), pixels.
    centre_px : (float, float)
        Image of the tip's pole, pixels.
    radius_px : (float, float)
        Image semi-axes of the outermost ring, pixels.
    """

    tip_radius: float = 20.0
    rings: int = 6
    pin_angle: float = 65.0
    image_size: tuple[int, int] = (640, 480)
    centre_px: tuple[float, float] = (332.5, 221.5)
    radius_px: tuple[float, float] = (177.0, 154.0)

    def __post_init__(self) -> None:
        if not (self.tip_radius > 0 and self.rings >= 1 and 0 < self.pin_angle < 90):
            raise ValueError("need tip_radius > 0, rings >= 1 and 0 < pin_angle < 90 degrees")

    @property
    def n_pins(self) -> int:
        """Number of pins: ``1 + 3 rings (rings + 1)``."""
        return 1 + 3 * self.rings * (self.rings + 1)

    def pins_mm(self) -> np.ndarray:
        """Pin positions projected on the tip plane ``(u, v)``, mm, shape (pins, 2)."""
        pts = [np.zeros((1, 2))]
        for k in range(1, self.rings + 1):
            theta = np.radians(self.pin_angle) * k / self.rings
            phi = np.arange(6 * k) * 2 * np.pi / (6 * k)
            r = self.tip_radius * np.sin(theta)
            pts.append(np.c_[r * np.cos(phi), r * np.sin(phi)])
        return np.vstack(pts)

    @property
    def scale(self) -> np.ndarray:
        """Pixels per mm on the tip plane along (u, v); v is flipped (image y points down)."""
        r_outer = self.tip_radius * np.sin(np.radians(self.pin_angle))
        return np.array([self.radius_px[0], -self.radius_px[1]]) / r_outer

    def to_pixels(self, uv: ArrayLike) -> np.ndarray:
        """Tip-plane points or displacements (mm) to pixel positions."""
        return np.asarray(self.centre_px) + np.asarray(uv) * self.scale

    def rest_pins(self) -> np.ndarray:
        """Pin positions of the undeformed tip, pixels, shape (pins, 2)."""
        return self.to_pixels(self.pins_mm())


def press_profile(frames: int) -> np.ndarray:
    """Fraction of the full press depth at each frame: a squared half sine, 0 to 1 and back.

    With 15 frames the deepest frames are 6-8, as in the real BRL tap.
    """
    if frames < 2:
        raise ValueError("a tap needs at least 2 frames")
    return np.sin(np.pi * np.arange(frames) / (frames - 1)) ** 2


class SimulatedTacTip(TactileSensor):
    """A simulated TacTip: pins pushed outward by the local indentation of the tip.

    Model (all lengths mm, in the sensor frame rotated by the pose's ``rz``):

    1. **Indentation.** The tip is a hemisphere of radius ``R`` whose pole is
       at the pose's position. At depth ``d`` below the pose, a tip-plane
       point ``q`` is at height ``z - d + R - sqrt(R^2 - |q|^2)``; the object
       indents it by ``delta(q) = max(0, h(q) - z_tip(q))`` where ``h`` is the
       object's height map.
    2. **Pin motion.** An indented patch stretches the soft skin outward, so
       each pin moves away from every indented point ``q`` in proportion to
       the indentation there, with a Gaussian fall-off of length ``kernel``:
       ``dp_i = gain * sum_q delta(q) K(|p_i - q|) (p_i - q) / |p_i - q| dA``.
       Pins inside a uniform contact are pushed from all sides and move
       little; pins at the rim of the contact move most, as on a real tip.
    3. **A tap** presses along a half-sine depth profile over ``frames``
       frames (peak at the middle frames). The skin relaxes slowly: a fraction
       ``residual`` of the peak displacement builds up after the peak and is
       still present in the last frame.
    4. **Noise**: tap-to-tap variation of press depth (``depth_sd``, mm),
       position (``position_sd``, mm, x and y) and rotation (``angle_sd``,
       degrees), and independent per-frame pin jitter (``jitter_px``).

    The default gain is calibrated so that a 5 mm press centred on a straight
    edge moves the most displaced pin by about 12 px at the middle frames and
    leaves about 2 px at the last frame, as in
    ``shared/data/real-tactip/abb_tactip_single_tap.mat`` (a 5 mm press on a
    flat surface then moves the pins by 12 px at most and 6.7 px on average,
    close to that recording's 12.1 and 6.8 px). The default noise is small,
    like the real rig's: the ABB arm repeats poses to 0.01 mm and the real
    tap's pins jitter by about 0.05 px between frames at rest.

    Parameters
    ----------
    scene : Surface
        The object(s) under the sensor, in the work frame.
    rng : numpy.random.Generator or int
        Source of all noise (a seed is turned into a Generator).
    geometry : TacTipGeometry, optional
        Pin layout and imaging.
    frames : int
        Frames recorded per tap.
    gain : float
        Pin displacement per unit of indentation-weighted area (dimensionless).
    kernel : float
        Fall-off length of the skin stretch, mm.
    residual : float
        Fraction of the peak displacement left at the end of a tap.
    depth_sd, position_sd, angle_sd, jitter_px : float
        Noise levels (mm, mm, degrees, pixels).
    grid : float
        Spacing of the contact-integration grid on the tip plane, mm.

    Examples
    --------
    >>> from activetouch.hardware.sim import Disk
    >>> tip = SimulatedTacTip(Disk(54.0, centre=(-54.0, 0.0)), rng=0)
    >>> tap = tip.taps_at([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]], depth=5.0)[0]
    >>> tap.shape
    (15, 127, 2)
    >>> peak = np.linalg.norm(tap - tap[0], axis=2).max(axis=1)
    >>> bool(8 < peak[6:9].max() < 16), int(np.argmax(peak)) in (6, 7, 8)
    (True, True)
    """

    def __init__(
        self,
        scene: Surface,
        rng: np.random.Generator | int,
        geometry: TacTipGeometry | None = None,
        frames: int = 15,
        gain: float = 0.0053,
        kernel: float = 6.0,
        residual: float = 0.17,
        depth_sd: float = 0.02,
        position_sd: float = 0.02,
        angle_sd: float = 0.1,
        jitter_px: float = 0.05,
        grid: float = 1.0,
    ) -> None:
        for name, v in dict(
            gain=gain,
            kernel=kernel,
            grid=grid,
            residual=residual,
            depth_sd=depth_sd,
            position_sd=position_sd,
            angle_sd=angle_sd,
            jitter_px=jitter_px,
        ).items():
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {v}")
        if kernel <= 0 or grid <= 0:
            raise ValueError("kernel and grid must be > 0")
        self.scene = scene
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.geometry = geometry or TacTipGeometry()
        self.frames = int(frames)
        self.profile = press_profile(self.frames)
        self.residual = float(residual)
        self.depth_sd, self.position_sd = float(depth_sd), float(position_sd)
        self.angle_sd, self.jitter_px = float(angle_sd), float(jitter_px)
        self.gain, self.kernel = float(gain), float(kernel)
        self.grid = float(grid)
        self._pins_mm = self.geometry.pins_mm()
        self.rest = self.geometry.rest_pins()
        self._build_contact_grid(float(grid))

    @property
    def n_pins(self) -> int:
        """Number of pins."""
        return self.geometry.n_pins

    def config(self) -> dict:
        """The model's parameters as plain JSON values (for metadata and cache keys)."""
        return {
            "geometry": dataclasses.asdict(self.geometry),
            "frames": self.frames,
            "gain": self.gain,
            "kernel": self.kernel,
            "residual": self.residual,
            "depth_sd": self.depth_sd,
            "position_sd": self.position_sd,
            "angle_sd": self.angle_sd,
            "jitter_px": self.jitter_px,
            "grid": self.grid,
        }

    def _build_contact_grid(self, spacing: float) -> None:
        r = self.geometry.tip_radius
        reach = r * np.sin(np.radians(min(self.geometry.pin_angle + 15.0, 89.0)))
        ax = np.arange(-reach, reach + spacing / 2, spacing)
        u, v = np.meshgrid(ax, ax, indexing="ij")
        keep = u**2 + v**2 <= reach**2
        self._grid = np.c_[u[keep], v[keep]]
        self._sag = r - np.sqrt(r**2 - np.sum(self._grid**2, axis=1))
        diff = self._pins_mm[:, None, :] - self._grid[None, :, :]  # (pins, G, 2)
        dist = np.linalg.norm(diff, axis=2)
        weight = np.exp(-0.5 * (dist / self.kernel) ** 2) * spacing**2
        unit = np.divide(diff, dist[..., None], out=np.zeros_like(diff), where=dist[..., None] > 0)
        # (G, pins * 2): the skin-stretch response of every pin to unit indentation at q
        self._response = (
            (self.gain * weight[..., None] * unit)
            .transpose(1, 0, 2)
            .reshape(self._grid.shape[0], -1)
        )

    def indentation(self, poses: ArrayLike, depths: ArrayLike) -> np.ndarray:
        """Indentation of the tip at every contact-grid point, mm.

        Parameters
        ----------
        poses : array_like, shape (n, 6)
            Sensor poses (pole position and rotation), mm and degrees.
        depths : array_like, shape (n, frames)
            Press depth below each pose at each frame, mm.

        Returns
        -------
        ndarray, shape (n, frames, G)
        """
        p = np.asarray(poses, dtype=float)
        rz = np.radians(p[:, 5])
        c, s = np.cos(rz)[:, None], np.sin(rz)[:, None]
        gx = p[:, :1] + c * self._grid[:, 0] - s * self._grid[:, 1]
        gy = p[:, 1:2] + s * self._grid[:, 0] + c * self._grid[:, 1]
        h = self.scene.height(gx, gy)  # (n, G)
        tip = p[:, 2, None, None] - np.asarray(depths, float)[:, :, None] + self._sag
        return np.maximum(h[:, None, :] - tip, 0.0)

    def displacements(self, poses: ArrayLike, depth: float) -> np.ndarray:
        """Noise-free pin displacements of a press held at ``depth`` mm, pixels, (n, pins, 2)."""
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        delta = self.indentation(p, np.full((p.shape[0], 1), float(depth)))[:, 0]
        return self._stretch(delta)

    def _stretch(self, delta: np.ndarray) -> np.ndarray:
        """Pin displacements (px, ``(..., pins, 2)``) of indentations ``delta`` (mm, ``(..., G)``).

        The product runs on one BLAS thread whatever ``OPENBLAS_NUM_THREADS``
        says: a two-thread product rounds a third of the taps differently
        (by 1 ulp), and the datasets collected from them, the models trained
        on those and the results would depend on the thread setting.
        """
        # imported here: activetouch.threads imports multiprocessing, which loads socket,
        # and importing a task (which imports this module) must not (tests/test_imports.py)
        from activetouch.threads import limited_threads

        with limited_threads(1):
            d_uv = delta @ self._response
        # the camera turns with the tip, so sensor-frame displacements map straight to pixels
        return d_uv.reshape(*d_uv.shape[:-1], self.n_pins, 2) * self.geometry.scale

    def taps_at(self, poses: ArrayLike, depth: float, chunk: int = 128) -> np.ndarray:
        """Simulate taps at many poses (no robot), with noise, vectorised.

        Parameters
        ----------
        poses : array_like, shape (n, 6)
            Tap poses in the work frame: the pole touches ``z`` at the start.
        depth : float
            Nominal press depth, mm.

        Returns
        -------
        ndarray, shape (n, frames, pins, 2)
            Pin positions, pixels.
        """
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        if p.ndim != 2 or p.shape[1] != 6 or not np.all(np.isfinite(p)):
            raise ValueError(f"poses must be a finite (n, 6) array, got shape {p.shape}")
        depth = float(depth)
        if not (np.isfinite(depth) and depth >= 0):
            raise ValueError(f"depth must be a non-negative number of mm, got {depth}")
        out = np.empty((p.shape[0], self.frames, self.n_pins, 2))
        for start in range(0, p.shape[0], chunk):
            out[start : start + chunk] = self._simulate(p[start : start + chunk], depth)
        return out

    def _simulate(self, poses: np.ndarray, depth: float) -> np.ndarray:
        n = poses.shape[0]
        jittered = poses.copy()
        jittered[:, :2] += self.rng.normal(0.0, self.position_sd, (n, 2))
        jittered[:, 5] += self.rng.normal(0.0, self.angle_sd, n)
        press = np.maximum(depth + self.rng.normal(0.0, self.depth_sd, n), 0.0)
        delta = self.indentation(jittered, press[:, None] * self.profile[None, :])
        elastic = self._stretch(delta)
        peak = int(np.argmax(self.profile))
        creep = np.clip((np.arange(self.frames) - peak) / (self.frames - 1 - peak), 0.0, 1.0)
        drift = self.residual * elastic[:, peak][:, None] * creep[None, :, None, None]
        noise = self.rng.normal(0.0, self.jitter_px, elastic.shape)
        return self.rest + elastic + drift + noise

    def tap(self, robot: Robot, pose: ArrayLike, depth: float) -> np.ndarray:
        """Press ``depth`` mm at ``pose`` through ``robot`` and return the simulated tap.

        The robot really makes the moves (so its limits apply); the pins are
        simulated from the pose that was commanded.
        """
        target = as_pose(pose)
        bottom = pressed_pose(target, depth)
        robot.move_linear(target)
        robot.move_linear(bottom)
        robot.move_linear(target)
        return self.taps_at(target[None, :], depth)[0]
