"""A client for the RAPID socket server of an ABB arm: a limit-checked :class:`Robot` over TCP."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.hardware.abb_protocol import (
    ACK_ERROR,
    ACK_OK,
    CODE,
    DEFAULT_PORT,
    INFO_END,
    INFO_MAX_BYTES,
    MOTION,
    REPLY_DATA,
    Command,
    encode_request,
)
from activetouch.hardware.circular_path import check_circular_move
from activetouch.hardware.robot import Robot, UnsafeMoveError, WorkspaceLimits, as_pose
from activetouch.hardware.transforms import (
    base_to_work,
    check_euler,
    to_quaternion_pose,
    work_to_base,
)

_IDENTITY = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


class RobotConnectionError(ConnectionError):
    """The link to the controller failed: refused, lost, timed out, or a short reply.

    The client closes its socket and refuses every further command until
    :meth:`AbbRobot.reconnect`, because the controller's state is unknown.
    """


class RobotProtocolError(RobotConnectionError):
    """The controller's reply did not follow the protocol (bad ack, bad length, bad values)."""


class RobotCommandError(RuntimeError):
    """The controller answered a command with an error ack.

    As after a :class:`RobotConnectionError`, the client refuses further
    commands until it is reconnected.
    """


@dataclass(frozen=True)
class JointLimits:
    """Bounds on the six joint angles, degrees, for :meth:`AbbRobot.move_joints`.

    Examples
    --------
    >>> JointLimits([-90] * 6, [90] * 6).check([0, 0, 0, 0, 95, 0])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    activetouch.hardware.robot.UnsafeMoveError: joint 5 target 95 deg is above its limit of 90 deg
    """

    low: Any
    high: Any

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=float).reshape(-1)
        high = np.asarray(self.high, dtype=float).reshape(-1)
        if low.shape != (6,) or high.shape != (6,) or not np.all(np.isfinite(np.r_[low, high])):
            raise ValueError("joint limits need 6 finite lows and 6 finite highs, degrees")
        if np.any(low >= high):
            raise ValueError(f"joint limits need low < high for every joint, got {low}, {high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def check(self, angles: ArrayLike) -> np.ndarray:
        """Return the angles as an array if every joint is within its bounds, else raise."""
        a = np.asarray(angles, dtype=float).reshape(-1)
        if a.shape != (6,):
            raise ValueError(f"joint angles are 6 finite numbers in degrees, got {a.tolist()}")
        if not np.all(np.isfinite(a)):
            raise UnsafeMoveError(f"joint angles must be finite, got {a.tolist()}")
        for i in range(6):
            if a[i] < self.low[i]:
                raise UnsafeMoveError(
                    f"joint {i + 1} target {a[i]:g} deg is below its limit of {self.low[i]:g} deg"
                )
            if a[i] > self.high[i]:
                raise UnsafeMoveError(
                    f"joint {i + 1} target {a[i]:g} deg is above its limit of {self.high[i]:g} deg"
                )
        return a


def _finite_number(name: str, value: float, positive: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (positive and v == 0):
        kind = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be a {kind} number, got {value!r}")
    return v


class AbbRobot(Robot):
    """An ABB arm driven through its RAPID socket server, every move checked before it is sent.

    Poses in this API are ``(x, y, z, rx, ry, rz)`` of the tool centre point
    (TCP) in the *work frame*, mm and degrees, with Euler convention
    ``euler`` (a :class:`scipy.spatial.transform.Rotation` sequence: ``"xyz"``
    extrinsic, ``"XYZ"`` intrinsic). The client converts them to base-frame
    ``(x, y, z, qw, qx, qy, qz)`` itself and keeps the controller's own work
    object at the base frame, so the numbers checked against ``limits`` are
    exactly the numbers that go on the wire.

    On connecting it sets, in order: the controller's work object to the base
    frame, the TCP, the speed (the lower of 20 and the limits), and a fine
    (stop-point) zone.

    Every failure (refused or lost connection, timeout, short or malformed
    reply, error ack, or an interrupt while waiting) closes the socket; the
    client then refuses further commands until :meth:`reconnect`, so a reply
    can never be read as the answer to a later command. Requests are built
    whole, then sent with one ``sendall``.

    Parameters
    ----------
    host : str
        The controller's address.
    port : int
        The RAPID server's port (5000 by default).
    limits : WorkspaceLimits
        Required: the box, angle bounds, keep-out cylinder and speed limits,
        in the work frame.
    timeout : float
        Seconds to wait for the reply to a command that does not move the arm
        (and to connect).
    move_timeout : float
        Seconds to wait for the reply to a move; the server replies when the
        move has finished, so this bounds the longest move.
    info_idle : float
        For :meth:`get_info` from a server that ends the text with no line
        feed (the Common Robot Interface server): the text is complete once
        no byte has come for this many seconds.
    euler : str
        Euler convention of all poses.
    work_frame : array_like, shape (6,)
        The work frame in the robot's base frame, ``(x, y, z, rx, ry, rz)``.
    tcp : array_like, shape (6,)
        The TCP in the flange frame, ``(x, y, z, rx, ry, rz)``.
    safe_pose : array_like, shape (6,), optional
        A work-frame pose inside the limits to return to
        (:meth:`return_to_safe_pose`, and on leaving a ``with`` block).
    joint_limits : JointLimits, optional
        Needed for :meth:`move_joints`, which is refused without them.

    Examples
    --------
    >>> from activetouch.hardware.sim import SimulatedAbbController
    >>> limits = WorkspaceLimits([-50, -50, 0], [50, 50, 80], 50.0, 30.0)
    >>> with SimulatedAbbController(time_scale=0) as controller:
    ...     with AbbRobot("127.0.0.1", controller.port, limits=limits) as robot:
    ...         robot.move_linear([10, 0, 40, 0, 0, 0])
    ...         print(robot.pose.round(3) + 0.0)
    ...         try:
    ...             robot.move_linear([10, 0, 90, 0, 0, 0])
    ...         except UnsafeMoveError as refused:
    ...             print(refused)
    [10.  0. 40.  0.  0.  0.]
    target z = 90 mm is above the workspace limit z <= 80 mm
    """

    def __init__(
        self,
        host: str,
        port: int = DEFAULT_PORT,
        *,
        limits: WorkspaceLimits,
        timeout: float = 5.0,
        move_timeout: float = 60.0,
        info_idle: float = 0.25,
        euler: str = "xyz",
        work_frame: ArrayLike = (0, 0, 0, 0, 0, 0),
        tcp: ArrayLike = (0, 0, 0, 0, 0, 0),
        safe_pose: ArrayLike | None = None,
        joint_limits: JointLimits | None = None,
    ) -> None:
        super().__init__(limits)
        self.host, self.port = str(host), int(port)
        self.timeout = _finite_number("timeout", timeout, positive=True)
        self.move_timeout = _finite_number("move_timeout", move_timeout, positive=True)
        self.info_idle = _finite_number("info_idle", info_idle, positive=True)
        self.euler = check_euler(euler)
        self._work_frame = as_pose(work_frame)
        self._tcp = as_pose(tcp)
        self.safe_pose = None if safe_pose is None else limits.check_pose(safe_pose)
        if joint_limits is not None and not isinstance(joint_limits, JointLimits):
            raise TypeError("joint_limits must be a JointLimits")
        self.joint_limits = joint_limits
        self._lock = threading.Lock()
        self._sock: socket.socket | None = None
        self._failure = "never connected"
        self.connect()

    def __repr__(self) -> str:
        state = "connected" if self.connected else f"disconnected: {self._failure}"
        return f"AbbRobot({self.host}:{self.port}, {state})"

    # -- the connection ----------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """Whether the client has a usable connection (no failure since it connected)."""
        return self._sock is not None

    def connect(self) -> None:
        """Open the connection and configure work object, TCP, speed and zone (see class doc).

        The first reply may take up to ``move_timeout``: a controller still
        finishing a move for a connection that was dropped serves the new one
        only afterwards.
        """
        if self._sock is not None:
            raise RobotConnectionError(f"already connected to {self.host}:{self.port}")
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.timeout)
        except OSError as exc:
            raise RobotConnectionError(
                f"could not connect to the ABB controller at {self.host}:{self.port}: {exc}"
            ) from exc
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = sock
        self._last_target = None
        self._speed = self.default_speed
        self._request(Command.SET_WORK_OBJECT, *_IDENTITY, wait=self.move_timeout)
        self._request(Command.SET_TCP, *to_quaternion_pose(self._tcp, self.euler))
        self._request(Command.SET_SPEED, *self._speed)
        self._request(Command.SET_ZONE, 1, 0.0, 0.0, 0.0)

    def reconnect(self) -> None:
        """Drop the connection (if any) and connect again, as after construction.

        The work object and the current TCP are set again, the speed goes back
        to the default (the lower of 20 and the limits) and the zone to fine
        stop points: a speed or zone set before is not carried over.
        """
        self._disconnect(polite=self.connected)
        self.connect()

    def close(self) -> None:
        """Send the close command (when the link is healthy) and close the socket. Idempotent."""
        self._disconnect(polite=True)

    def _disconnect(self, polite: bool) -> None:
        with self._lock:
            sock, self._sock = self._sock, None
            self._failure = "closed"
        if sock is None:
            return
        try:
            if polite:
                sock.sendall(encode_request(Command.CLOSE))
        except OSError:
            pass  # the socket is being closed either way; the server treats both alike
        finally:
            sock.close()

    def __enter__(self) -> AbbRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        """Return to :attr:`safe_pose` (if one is set), then close."""
        try:
            if self.safe_pose is not None:
                self.return_to_safe_pose()
        finally:
            self.close()

    # -- requests and replies --------------------------------------------------------------

    def _request(self, command: Command, *values: float, wait: float | None = None) -> Any:
        """Send one command and read its reply, within ``wait`` s (by default by command)."""
        request = encode_request(command, *values)
        if wait is None:
            wait = self.move_timeout if command in MOTION else self.timeout
        with self._lock:
            sock = self._sock
            if sock is None:
                raise RobotConnectionError(
                    f"refusing {command.name}: not connected to {self.host}:{self.port} "
                    f"({self._failure}); call reconnect()"
                )
            try:
                return self._exchange(sock, command, request, wait)
            except BaseException as exc:
                self._sock, self._failure = None, f"{command.name} failed: {exc!r}"
                sock.close()
                if isinstance(exc, (RobotConnectionError, RobotCommandError)):
                    raise
                if isinstance(exc, OSError):
                    raise RobotConnectionError(
                        f"{command.name} to {self.host}:{self.port} failed: {exc!r}"
                    ) from exc
                raise

    def _exchange(self, sock: socket.socket, command: Command, request: bytes, wait: float) -> Any:
        sock.settimeout(self.timeout)
        sock.sendall(request)
        if command is Command.CLOSE:
            return None
        deadline = time.monotonic() + wait
        (ack,) = CODE.unpack(self._recv_exactly(sock, CODE.size, deadline, command))
        if ack == ACK_ERROR:
            raise RobotCommandError(f"the controller answered {command.name} with an error ack")
        if ack != ACK_OK:
            raise RobotProtocolError(f"bad ack {ack} to {command.name}: expected 1 (ok) or 0")
        if command is Command.GET_INFO:
            return self._recv_info(sock, deadline)
        data = REPLY_DATA[command]
        values = data.unpack(self._recv_exactly(sock, data.size, deadline, command))
        if not np.all(np.isfinite(values)):
            raise RobotProtocolError(f"the reply to {command.name} has non-finite values {values}")
        if command is Command.GET_POSE and abs(np.linalg.norm(values[3:]) - 1.0) > 1e-3:
            raise RobotProtocolError(f"get_pose replied a quaternion that is not unit: {values}")
        return values

    def _recv_exactly(
        self, sock: socket.socket, n: int, deadline: float, command: Command
    ) -> bytes:
        buf = bytearray()
        while len(buf) < n:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise RobotConnectionError(
                    f"timed out waiting for the reply to {command.name}: got {len(buf)} of "
                    f"{n} bytes"
                )
            sock.settimeout(remaining)
            try:
                chunk = sock.recv(n - len(buf))
            except TimeoutError:
                continue  # the loop reports the timeout with the byte count
            if not chunk:
                raise RobotConnectionError(
                    f"the controller closed the connection after {len(buf)} of {n} bytes "
                    f"of the reply to {command.name}"
                )
            buf += chunk
        return bytes(buf)

    def _recv_info(self, sock: socket.socket, deadline: float) -> str:
        buf = bytearray()
        while not buf.endswith(INFO_END):
            if len(buf) > INFO_MAX_BYTES:
                raise RobotProtocolError(
                    f"get_info text is longer than {INFO_MAX_BYTES} bytes with no line feed"
                )
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise RobotConnectionError("timed out waiting for the get_info text")
            sock.settimeout(min(remaining, self.info_idle) if buf else remaining)
            try:
                chunk = sock.recv(INFO_MAX_BYTES + 1 - len(buf))
            except TimeoutError:
                if buf:
                    break  # no terminator: a server that sends none has gone quiet
                continue
            if not chunk:
                raise RobotConnectionError("the controller closed the connection during get_info")
            if INFO_END in chunk[:-1]:
                raise RobotProtocolError("bytes followed the line feed that ends get_info's text")
            buf += chunk
        text = bytes(buf).removesuffix(INFO_END)
        if not all(0x20 <= b < 0x7F for b in text):
            raise RobotProtocolError(f"get_info's text is not printable ASCII: {text!r}")
        return text.decode("ascii")

    # -- commands ----------------------------------------------------------------------------

    def get_info(self) -> str:
        """The controller's text: serial number, software version, robot type, address.

        The reply is the ack and up to 80 ASCII bytes with no length prefix.
        The text ends at a line feed (this project's RAPID module and simulated
        controller send one) or, from a server that sends none, once no byte
        has arrived for ``info_idle`` seconds.
        """
        return self._request(Command.GET_INFO)

    @property
    def work_frame(self) -> np.ndarray:
        """The work frame in the base frame, ``(x, y, z, rx, ry, rz)``, mm and degrees."""
        return self._work_frame.copy()

    @property
    def tcp(self) -> np.ndarray:
        """The TCP in the flange frame, ``(x, y, z, rx, ry, rz)``, mm and degrees."""
        return self._tcp.copy()

    def set_work_object(self, work_frame: ArrayLike) -> None:
        """Use a new work frame (in the base frame) for poses and limits from now on.

        Nothing is sent: the controller's work object stays at the base frame
        and the conversion happens here. The limits move with the frame.
        """
        self._work_frame = as_pose(work_frame)
        self._last_target = None

    def set_tcp(self, tcp: ArrayLike) -> None:
        """Set the TCP, ``(x, y, z, rx, ry, rz)`` in the flange frame (mm, degrees)."""
        t = as_pose(tcp)
        self._last_target = None
        self._request(Command.SET_TCP, *to_quaternion_pose(t, self.euler))
        self._tcp = t

    def set_zone(
        self,
        tcp_mm: float = 0.0,
        orientation_mm: float = 0.0,
        orientation_deg: float = 0.0,
        point_motion: bool = False,
    ) -> None:
        """Set the corner zone of moves (fine stop points with ``point_motion``).

        A zone lets the controller blend into the next move up to ``tcp_mm``
        from a target, and answer a move before it has stopped. The blended
        corner stays inside the workspace box (it is convex) but may cut up
        to ``tcp_mm`` towards a keep-out cylinder, which the checks do not
        model: keep zones small near one.
        """
        zone = [
            _finite_number(n, v)
            for n, v in (
                ("tcp_mm", tcp_mm),
                ("orientation_mm", orientation_mm),
                ("orientation_deg", orientation_deg),
            )
        ]
        self._request(Command.SET_ZONE, int(bool(point_motion)), *zone)

    def _set_speed(self, linear: float, angular: float) -> None:
        if np.any(np.float32([linear, angular]) <= 0):
            raise UnsafeMoveError(
                f"speeds {linear:g} mm/s, {angular:g} deg/s would be sent as 0 in float32"
            )
        self._request(Command.SET_SPEED, linear, angular)

    def _move_linear(self, pose: np.ndarray) -> None:
        self._request(Command.MOVE_LINEAR, *work_to_base(pose, self._work_frame, self.euler))

    def move_circular(self, via: ArrayLike, end: ArrayLike) -> None:
        """Move along the circle from the current pose through ``via`` to ``end`` (blocking).

        Checked before sending by
        :func:`~activetouch.hardware.circular_path.check_circular_move`: via
        and end poses as linear targets, the whole arc against the box
        exactly, and against the keep-out cylinder to within 0.01 mm. The via
        and end poses are checked against the box before the current pose is
        read, so such a refusal sends nothing.
        """
        self.limits.check_pose(via)
        self.limits.check_pose(end)
        start = self._last_target if self._last_target is not None else self.pose
        via_p, end_p = check_circular_move(self.limits, start, via, end)
        self._request(
            Command.MOVE_CIRCULAR,
            *work_to_base(via_p, self._work_frame, self.euler),
            *work_to_base(end_p, self._work_frame, self.euler),
        )
        self._last_target = end_p

    def move_joints(self, angles: ArrayLike) -> None:
        """Move to joint angles (degrees, base to wrist), checked against :attr:`joint_limits`.

        The client has no model of the arm's kinematics, so the Cartesian
        path of a joint move is not checked against the workspace: use it
        only to reach a known configuration, with tight joint limits.
        """
        if self.joint_limits is None:
            raise UnsafeMoveError("move_joints is refused: no joint_limits were configured")
        target = self.joint_limits.check(angles)
        self._last_target = None
        self._request(Command.MOVE_JOINTS, *target)

    def get_joint_angles(self) -> np.ndarray:
        """The six joint angles, degrees, shape (6,)."""
        return np.array(self._request(Command.GET_JOINT_ANGLES), dtype=float)

    def get_pose(self) -> np.ndarray:
        """The TCP pose in the work frame, ``(x, y, z, rx, ry, rz)``, mm and degrees, shape (6,)."""
        values = self._request(Command.GET_POSE)
        return base_to_work(values, self._work_frame, self.euler)

    def _read_pose(self) -> np.ndarray:
        return self.get_pose()

    def return_to_safe_pose(self) -> None:
        """Retract straight up (work-frame +z) to the safe height, then move to :attr:`safe_pose`.

        Reconnects first if the link has failed. Both moves are checked like
        any linear move.
        """
        if self.safe_pose is None:
            raise ValueError("no safe_pose was configured")
        if not self.connected:
            self.reconnect()
        here = self._last_target if self._last_target is not None else self.pose
        if here[2] < self.safe_pose[2]:
            self.move_linear(np.r_[here[:2], self.safe_pose[2], here[3:]])
        self.move_linear(self.safe_pose)
