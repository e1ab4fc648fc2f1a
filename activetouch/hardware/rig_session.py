"""A connected rig: the limit-checked ABB client, the TacTip camera, and the way between sites."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from activetouch.hardware.abb import AbbRobot
from activetouch.hardware.rig import SIM, RigConfig, RigConfigError, RobotAddress
from activetouch.hardware.robot import UnsafeMoveError, as_pose
from activetouch.hardware.sim.abb_controller import SimulatedAbbController
from activetouch.hardware.sim.camera import SimulatedCamera
from activetouch.hardware.sim.scene import Surface
from activetouch.hardware.sim.tactip import SimulatedTacTip
from activetouch.hardware.tactip import TacTipCamera
from activetouch.hardware.transforms import to_quaternion_pose, work_to_base

_log = logging.getLogger(__name__)

SIM_FPS = 60.0
"""Frame rate of the simulated camera, frames per simulated second."""


def _quat(q: np.ndarray) -> Rotation:
    return Rotation.from_quat([q[4], q[5], q[6], q[3]])


def flange_pose(pose: ArrayLike, work_frame: ArrayLike, tcp: ArrayLike, euler: str) -> np.ndarray:
    """The base-frame flange pose ``(x, y, z, qw, qx, qy, qz)`` that puts the TCP at ``pose``.

    ``pose`` is in the work frame and ``tcp`` in the flange frame (mm, degrees).

    Examples
    --------
    >>> flange_pose([0, 0, 40, 0, 0, 0], [100, 0, 0, 0, 0, 0], [0, 0, 50, 0, 0, 0], "xyz").tolist()
    [100.0, 0.0, -10.0, 1.0, 0.0, 0.0, 0.0]
    """
    tcp_in_base = work_to_base(pose, work_frame, euler)
    tool = to_quaternion_pose(tcp, euler)
    rot = _quat(tcp_in_base) * _quat(tool).inv()
    x, y, z, w = rot.as_quat()
    q = np.array([w, x, y, z])
    return np.r_[tcp_in_base[:3] - rot.apply(tool[:3]), -q if w < 0 else q] + 0.0


class Rig:
    """A rig opened for a session: the arm at its safe pose, the camera calibrated.

    Opening connects :class:`~activetouch.hardware.AbbRobot` (every move is
    checked against the rig's limits before it is sent), moves the arm to the
    safe pose (straight up to the safe height first, so a session that was
    killed mid-tap lifts off the object before it goes anywhere), sets the
    tap speed, opens the camera and calibrates it: from ``reference`` if
    given (the pin order of earlier data), else by detecting the pins with
    the tip at rest at the safe pose.

    Closing, which leaving a ``with`` block does normally, on an exception
    or on Ctrl-C, returns the arm to the safe pose (up, then across, at the
    travel speed) and releases everything.
    If the return fails while another error is on its way out, the failure is
    logged and the first error is raised; otherwise the failure is raised.

    With the robot address ``sim``, a :class:`~activetouch.hardware.sim.SimulatedAbbController`
    is started on loopback (a free port) with the TCP at the safe pose, and
    the real client connects to it over TCP. With the camera source ``sim``
    (which needs the simulated robot), a
    :class:`~activetouch.hardware.sim.SimulatedCamera` films a
    :class:`~activetouch.hardware.sim.SimulatedTacTip` over ``scene`` at the
    controller's live pose, at :data:`SIM_FPS` frames per simulated second,
    with the simulated tip's own pin order; the rig file's frame processing
    and detector settings are for a real camera and are not used.

    Parameters
    ----------
    config : RigConfig
        The rig.
    robot : str or RobotAddress
        ``abb://HOST:PORT`` or ``sim``.
    camera : int or str
        Device index, video file, or ``sim``.
    scene : Surface, optional
        What the simulated camera films (needed with ``camera="sim"``).
    reference : array_like, shape (pins, 2), optional
        Reference pin positions, pixels, in the order the taps report them.
    time_scale : float
        Real seconds per simulated second of the simulated controller (> 0
        with the simulated camera, which films in real time).
    sim_seed : int
        Seed of the simulated tip's noise.

    Examples
    --------
    >>> from activetouch.tasks.benches import OrientationBench
    >>> from activetouch.hardware.rig import CameraConfig, RobotConfig
    >>> from activetouch.hardware import WorkspaceLimits
    >>> limits = WorkspaceLimits([-20, -20, -10], [80, 20, 40], 50, 50, [-1, -1, -180], [1, 1, 180])
    >>> robot = RobotConfig(limits, np.zeros(6), np.zeros(6), np.array([0, 0, 30, 0, 0, 0.0]),
    ...                     20.0, (20.0, 20.0), (40.0, 40.0))
    >>> bench = OrientationBench([54, 0, 0, 0, 0, 0], radius=54.0)
    >>> config = RigConfig(robot, CameraConfig(), {bench.task: bench})
    >>> with Rig(config, "sim", "sim", scene=bench.scene(), time_scale=0.1) as rig:
    ...     rig.travel([54, 0, 5, 0, 0, 0])
    ...     tap = rig.camera.tap(rig.robot, [54, 0, 0, 0, 0, 0], depth=5.0)
    >>> tap.shape, rig.final_pose[:3].round(3).tolist()
    ((15, 127, 2), [0.0, 0.0, 30.0])
    """

    def __init__(
        self,
        config: RigConfig,
        robot: str | RobotAddress,
        camera: int | str,
        *,
        scene: Surface | None = None,
        reference: ArrayLike | None = None,
        time_scale: float = 1.0,
        sim_seed: int = 0,
    ) -> None:
        self.config = config
        self.address = robot if isinstance(robot, RobotAddress) else RobotAddress.parse(robot)
        self.source = camera
        self.controller: SimulatedAbbController | None = None
        self.robot: AbbRobot | None = None
        self.camera: TacTipCamera | None = None
        self.final_pose: np.ndarray | None = None
        self._closed = False
        sim_camera = camera == SIM
        if sim_camera and not self.address.simulated:
            raise RigConfigError(
                "the simulated camera films the simulated robot only: use --robot sim"
            )
        if sim_camera and scene is None:
            raise RigConfigError("the simulated camera needs a scene to film")
        if self.address.simulated and not (np.isfinite(time_scale) and time_scale > 0):
            raise RigConfigError(f"the simulated rig needs a time scale > 0, got {time_scale}")
        try:
            self._open(scene, reference, float(time_scale), int(sim_seed))
        except BaseException:
            self.close(quiet=True)
            raise

    @classmethod
    def for_task(
        cls,
        config: RigConfig,
        task: str,
        robot: str | RobotAddress,
        camera: int | str,
        **options: Any,
    ) -> Rig:
        """Open the rig for ``task``: the simulated camera, if chosen, films that task's bench."""
        scene = config.bench(task).scene() if camera == SIM else None
        return cls(config, robot, camera, scene=scene, **options)

    def _open(
        self, scene: Surface | None, reference: ArrayLike | None, time_scale: float, seed: int
    ) -> None:
        r = self.config.robot
        host, port = self.address.host, self.address.port
        if self.address.simulated:
            start = flange_pose(r.safe_pose, r.work_frame, r.tcp, r.euler)
            self.controller = SimulatedAbbController(time_scale=time_scale, pose=start).start()
            host, port = self.controller.address
        self.robot = AbbRobot(
            host,
            port,
            limits=r.limits,
            timeout=r.timeout,
            move_timeout=r.move_timeout,
            euler=r.euler,
            work_frame=r.work_frame,
            tcp=r.tcp,
            safe_pose=r.safe_pose,
        )
        try:
            self._return()
        except UnsafeMoveError as exc:
            raise UnsafeMoveError(
                f"cannot move the arm from {self.robot.pose.round(1).tolist()} to the safe pose "
                f"({exc}); jog it into the workspace first"
            ) from None
        self.robot.set_speed(*r.tap_speed)
        c = self.config.camera
        if self.source == SIM:
            assert self.controller is not None and scene is not None
            controller, frame, euler = self.controller, r.work_frame, r.euler
            tip = SimulatedTacTip(scene, rng=np.random.default_rng(seed))
            source = SimulatedCamera(
                tip,
                lambda: controller.work_pose(frame, euler),
                fps=SIM_FPS / time_scale,
                rng=np.random.default_rng([seed, 1]),
            )
            self.camera = TacTipCamera(
                source, frames=c.frames, frame_timeout=c.frame_timeout, reference=tip.rest
            )
            return
        self.camera = TacTipCamera(
            self.source,
            frame_size=c.frame_size,
            exposure=c.exposure,
            warmup=c.warmup,
            processor=c.processing,
            detector=c.detector,
            max_distance=c.max_distance,
            frames=c.frames,
            frame_timeout=c.frame_timeout,
        )
        self.camera.calibrate(reference)

    # -- moving ---------------------------------------------------------------------------------

    def travel(self, pose: ArrayLike) -> None:
        """Go to ``pose`` by way of the travel height: straight up, across, then down.

        Up and across run at the travel speed, the way down at the tap speed.
        Each move is a limit-checked linear move.
        """
        target = as_pose(pose)
        r = self.config.robot
        here = self.robot.pose
        height = max(r.travel_height, here[2])
        self.robot.set_speed(*r.travel_speed)
        if here[2] < height:
            self.robot.move_linear(np.r_[here[:2], height, here[3:]])
        self.robot.move_linear(np.r_[target[:2], height, target[3:]])
        self.robot.set_speed(*r.tap_speed)
        self.robot.move_linear(target)

    def _return(self) -> None:
        """Straight up to the safe height, then to the safe pose, at the travel speed."""
        if self.robot.connected:
            self.robot.set_speed(*self.config.robot.travel_speed)
        self.robot.return_to_safe_pose()

    # -- description and closing ------------------------------------------------------------------

    def metadata(self) -> dict[str, Any]:
        """What a dataset records about the rig (JSON)."""
        return {
            "robot_address": str(self.address),
            "robot_info": self.robot.get_info(),
            "camera_source": self.source if isinstance(self.source, int) else str(self.source),
            "simulated": self.controller is not None,
            "rig": self.config.to_dict(connection=False),
            "rig_digest": self.config.digest(),
            "reference_pins": self.camera.reference.tolist(),
        }

    def close(self, quiet: bool = False) -> None:
        """Return the arm to the safe pose, then release the arm, camera and controller.

        Idempotent. With ``quiet`` a failed return is logged instead of raised.
        """
        if self._closed:
            return
        self._closed = True
        try:
            if self.robot is not None:
                self._return()
                self.final_pose = self.robot.pose
        except BaseException as failure:
            if not quiet:
                raise
            _log.error("the arm could not be returned to the safe pose: %s", failure)
        finally:
            for part in (self.robot, self.camera, self.controller):
                if part is not None:
                    (part.stop if part is self.controller else part.close)()

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, exc_type: type | None, *exc: object) -> None:
        self.close(quiet=exc_type is not None)
