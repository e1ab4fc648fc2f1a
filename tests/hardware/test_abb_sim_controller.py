"""AbbRobot against the simulated controller over real loopback sockets, faults included."""

import socket
import struct
import threading
import time

import numpy as np
import pytest

from activetouch.hardware import (
    AbbRobot,
    JointLimits,
    RobotCommandError,
    RobotConnectionError,
    RobotProtocolError,
    UnsafeMoveError,
    WorkspaceLimits,
)
from activetouch.hardware.abb_protocol import Command, encode_request
from activetouch.hardware.sim import Fault, SimulatedAbbController
from activetouch.hardware.transforms import work_to_base


def connect(controller, limits, **kwargs):
    kwargs.setdefault("timeout", 2.0)
    return AbbRobot(*controller.address, limits=limits, **kwargs)


def test_moves_configuration_and_reads(controller, limits):
    with connect(controller, limits, tcp=[0, 0, 40, 0, 0, 0]) as robot:
        assert robot.get_info() == controller.info
        assert controller.tcp.tolist() == [0, 0, 40, 1, 0, 0, 0]
        assert controller.work_object.tolist() == [0, 0, 0, 1, 0, 0, 0]
        assert controller.speed == (20.0, 20.0) and controller.zone == (True, 0, 0, 0)
        robot.set_speed(40, 30)
        robot.set_zone(2.0, 3.0, 0.5)
        assert controller.speed == (40.0, 30.0) and controller.zone == (False, 2.0, 3.0, 0.5)
        robot.move_linear([10, -20, 30, 0, 0, 45])
        assert robot.pose == pytest.approx([10, -20, 30, 0, 0, 45], abs=1e-4)
        assert controller.work_pose() == pytest.approx([10, -20, 30, 0, 0, 45], abs=1e-4)
        # a 10 mm longer TCP with the flange held still: the TCP is 10 mm further along
        # the tool's z axis, which (the tool only turned about z) is the base's +z
        robot.set_tcp([0, 0, 50, 0, 0, 0])
        assert robot.pose == pytest.approx([10, -20, 40, 0, 0, 45], abs=1e-4)
        assert robot.get_joint_angles().tolist() == [0] * 6


def test_the_work_frame_is_applied_in_the_client(controller, limits):
    frame = [300, -100, 50, 0, 0, 90]
    with connect(controller, limits, work_frame=frame) as robot:
        robot.move_linear([10, 0, 5, 0, 0, 0])
        # the controller holds the base-frame pose: work x is base y
        assert controller.pose == pytest.approx(work_to_base([10, 0, 5, 0, 0, 0], frame), abs=1e-4)
        assert controller.pose[:3] == pytest.approx([300, -90, 55], abs=1e-4)
        assert robot.pose == pytest.approx([10, 0, 5, 0, 0, 0], abs=1e-4)
        robot.set_work_object([0, 0, 0, 0, 0, 0])
        assert robot.work_frame.tolist() == [0] * 6
        assert robot.pose[:3] == pytest.approx([300, -90, 55], abs=1e-4)


def test_moves_take_simulated_time_at_the_set_speed(controller, limits):
    with connect(controller, limits) as robot:
        robot.set_speed(10, 30)
        robot.move_linear([0, 0, 20, 0, 0, 0])  # 20 mm at 10 mm/s
        assert controller.elapsed == pytest.approx(2.0, rel=1e-5)
        robot.move_linear([0, 0, 20, 0, 0, 90])  # 90 deg at 30 deg/s
        assert controller.elapsed == pytest.approx(5.0, rel=1e-5)
        # a half circle of radius 20 mm: 20 pi mm at 10 mm/s
        robot.move_linear([20, 0, 20, 0, 0, 0])
        before = controller.elapsed
        robot.move_circular([0, 20, 20, 0, 0, 0], [-20, 0, 20, 0, 0, 0])
        assert controller.elapsed - before == pytest.approx(2 * np.pi, rel=1e-4)
        assert robot.pose == pytest.approx([-20, 0, 20, 0, 0, 0], abs=1e-4)


def test_the_live_pose_follows_the_path_while_a_move_runs(limits):
    with SimulatedAbbController(time_scale=1.0) as sim:
        with connect(sim, limits) as robot:
            robot.set_speed(50, 50)
            seen = []
            done = threading.Event()

            def watch():
                while not done.is_set():
                    seen.append(sim.work_pose())
                    time.sleep(0.005)

            watcher = threading.Thread(target=watch)
            watcher.start()
            robot.move_linear([0, 0, 40, 0, 0, 0])  # 0.8 s of real time
            done.set()
            watcher.join()
    z = np.array([p[2] for p in seen])
    assert np.all(np.diff(z) >= -1e-9)  # monotonic along the path
    assert np.any((z > 1) & (z < 39))  # and seen in between
    assert np.allclose(np.array(seen)[:, [0, 1, 3, 4, 5]], 0, atol=1e-6)


def test_replies_sent_byte_by_byte_are_read_whole(limits):
    with SimulatedAbbController(time_scale=0, byte_delay=0.002) as sim:
        with connect(sim, limits) as robot:
            assert robot.get_info() == sim.info
            robot.move_linear([1, 2, 3, 0, 0, 0])
            assert robot.pose == pytest.approx([1, 2, 3, 0, 0, 0], abs=1e-4)
            assert robot.get_joint_angles().tolist() == [0] * 6


def test_a_dropped_connection_raises_and_the_client_refuses_until_reconnected(controller, limits):
    robot = connect(controller, limits)
    robot.move_linear([0, 0, 10, 0, 0, 0])
    controller.inject(Fault.DROP, Command.MOVE_LINEAR)
    with pytest.raises(RobotConnectionError, match="closed the connection after 0 of 2 bytes"):
        robot.move_linear([0, 0, 50, 0, 0, 0])
    assert not robot.connected
    with pytest.raises(RobotConnectionError, match=r"refusing GET_POSE.*reconnect"):
        robot.get_pose()
    with pytest.raises(RobotConnectionError, match="refusing SET_SPEED"):
        robot.set_speed(10, 10)
    robot.reconnect()
    assert robot.pose == pytest.approx([0, 0, 10, 0, 0, 0], abs=1e-4)  # the move never ran
    robot.close()


@pytest.mark.parametrize(
    ("fault", "command", "error", "message"),
    [
        (Fault.SHORT_REPLY, Command.GET_POSE, RobotConnectionError, "after 13 of 28 bytes"),
        (Fault.SHORT_REPLY, Command.MOVE_LINEAR, RobotConnectionError, "after 1 of 2 bytes"),
        (Fault.BAD_ACK, Command.GET_POSE, RobotProtocolError, "bad ack 7 to GET_POSE"),
        (Fault.BAD_VALUES, Command.GET_JOINT_ANGLES, RobotProtocolError, "non-finite"),
        (Fault.ERROR_ACK, Command.GET_POSE, RobotCommandError, "error ack"),
        (Fault.STALL, Command.GET_POSE, RobotConnectionError, "timed out .* got 0 of 2 bytes"),
        (Fault.SHORT_REPLY, Command.GET_INFO, RobotConnectionError, "closed .* during get_info"),
    ],
)
def test_bad_replies_raise_clearly_and_break_the_link(
    controller, limits, fault, command, error, message
):
    robot = connect(controller, limits, timeout=0.3)
    controller.inject(fault, command)
    with pytest.raises(error, match=message):
        if command is Command.MOVE_LINEAR:
            robot.move_linear([0, 0, 5, 0, 0, 0])
        elif command is Command.GET_JOINT_ANGLES:
            robot.get_joint_angles()
        elif command is Command.GET_INFO:
            robot.get_info()
        else:
            robot.get_pose()
    assert not robot.connected
    with pytest.raises(RobotConnectionError, match="refusing"):
        robot.get_info()
    robot.reconnect()
    assert robot.get_info() == controller.info
    robot.close()


def test_an_error_ack_leaves_the_speed_unchanged(controller, limits):
    robot = connect(controller, limits)
    controller.inject(Fault.ERROR_ACK, Command.SET_SPEED)
    with pytest.raises(RobotCommandError):
        robot.set_speed(45, 45)
    assert (robot.linear_speed, robot.angular_speed) == (20.0, 20.0)
    assert controller.speed == (20.0, 20.0)
    robot.close()


def test_an_interrupt_while_waiting_breaks_the_link(controller, limits, monkeypatch):
    robot = connect(controller, limits)

    def interrupted(*args):
        raise KeyboardInterrupt  # as Ctrl-C arrives while the client waits for a reply

    monkeypatch.setattr(robot, "_exchange", interrupted)
    with pytest.raises(KeyboardInterrupt):
        robot.get_pose()
    monkeypatch.undo()
    assert not robot.connected
    robot.reconnect()
    assert robot.connected
    robot.close()


def test_connection_refused_is_a_clear_error(limits):
    with SimulatedAbbController() as sim:
        port = sim.port
    with pytest.raises(RobotConnectionError, match=f"could not connect .*127.0.0.1:{port}"):
        AbbRobot("127.0.0.1", port, limits=limits, timeout=0.5)


def test_the_controller_stopping_is_a_connection_error(limits):
    sim = SimulatedAbbController(time_scale=0).start()
    robot = connect(sim, limits)
    sim.stop()
    with pytest.raises(RobotConnectionError):
        robot.get_pose()


def test_return_to_safe_pose_retracts_straight_up_first(controller, limits):
    safe = [0, 0, 60, 0, 0, 0]
    with connect(controller, limits, safe_pose=safe) as robot:
        robot.move_linear([30, 10, 50, 0, 0, 0])
        robot.move_linear([30, 10, -5, 0, 0, 10])  # pressed into something
        controller.history.clear()
        robot.return_to_safe_pose()
        moves = [v for c, v in controller.history if c is Command.MOVE_LINEAR]
        assert np.array(moves[0][:3]) == pytest.approx([30, 10, 60], abs=1e-4)
        assert np.array(moves[1][:3]) == pytest.approx([0, 0, 60], abs=1e-4)
        robot.move_linear([30, 10, 5, 0, 0, 0])
    # leaving the with block returned the arm too
    assert controller.work_pose() == pytest.approx(safe, abs=1e-4)


def test_return_to_safe_pose_reconnects_after_a_failure(controller, limits):
    robot = connect(controller, limits, safe_pose=[0, 0, 60, 0, 0, 0])
    robot.move_linear([10, 0, 0, 0, 0, 0])
    controller.inject(Fault.DROP)
    with pytest.raises(RobotConnectionError):
        robot.get_pose()
    robot.return_to_safe_pose()
    assert controller.work_pose() == pytest.approx([0, 0, 60, 0, 0, 0], abs=1e-4)
    robot.close()
    with pytest.raises(ValueError, match="no safe_pose"):
        connect(controller, limits).return_to_safe_pose()


def test_joint_moves_need_joint_limits(controller, limits):
    with connect(controller, limits) as robot:
        with pytest.raises(UnsafeMoveError, match="no joint_limits"):
            robot.move_joints([0] * 6)
    with connect(controller, limits, joint_limits=JointLimits([-90] * 6, [90] * 6)) as robot:
        with pytest.raises(UnsafeMoveError, match="joint 2 target -95 deg is below"):
            robot.move_joints([0, -95, 0, 0, 0, 0])
        robot.move_joints([10, 20, 30, 40, 50, 60])
        assert robot.get_joint_angles() == pytest.approx([10, 20, 30, 40, 50, 60])
        # after a joint move the Cartesian pose is read again for the next path check
        assert robot._last_target is None


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(timeout=0),
        dict(move_timeout=-1),
        dict(euler="xxz"),
        dict(joint_limits=([-1] * 6, [1] * 6)),
    ],
)
def test_bad_configuration_is_refused_before_connecting(limits, kwargs):
    with pytest.raises((ValueError, TypeError)):
        AbbRobot("127.0.0.1", 1, limits=limits, **kwargs)


def test_a_safe_pose_outside_the_limits_is_refused(limits):
    with pytest.raises(UnsafeMoveError, match="z = 500"):
        AbbRobot("127.0.0.1", 1, limits=limits, safe_pose=[0, 0, 500, 0, 0, 0])


def test_set_zone_rejects_negative_values(controller, limits):
    with connect(controller, limits) as robot:
        with pytest.raises(ValueError, match="tcp_mm"):
            robot.set_zone(-1.0)
        assert robot.connected  # nothing was sent


def test_limits_are_required(controller):
    with pytest.raises(TypeError):
        AbbRobot(*controller.address)  # no limits argument
    with pytest.raises(TypeError, match="limits are not optional"):
        AbbRobot(*controller.address, limits=None)


# -- the simulated controller's own behaviour, over a raw socket -------------------------------


def raw(controller):
    s = socket.create_connection(controller.address, timeout=2)
    return s


def recv_all(s):
    out = b""
    while chunk := s.recv(100):
        out += chunk
    return out


def test_sim_binds_loopback_by_default():
    sim = SimulatedAbbController()
    assert sim.host == "127.0.0.1"
    with sim:
        assert sim._listener.getsockname()[0] == "127.0.0.1"


def test_sim_answers_an_unknown_command_with_an_error_and_hangs_up(controller):
    with raw(controller) as s:
        s.sendall(struct.pack(">H", 42))
        assert recv_all(s) == b"\x00\x00"


def test_sim_answers_an_incomplete_request_with_an_error_and_hangs_up():
    with SimulatedAbbController(time_scale=0, request_timeout=0.2) as sim, raw(sim) as s:
        s.sendall(encode_request(Command.MOVE_LINEAR, 1, 2, 3, 1, 0, 0, 0)[:12])
        assert recv_all(s) == b"\x00\x00"
        assert sim.pose.tolist() == [0, 0, 0, 1, 0, 0, 0]


def test_sim_rejects_bad_values_but_stays_in_step(controller):
    with raw(controller) as s:
        s.sendall(encode_request(Command.MOVE_LINEAR, 1, 2, 3, 2, 0, 0, 0))  # not unit
        assert s.recv(2) == b"\x00\x00"
        s.sendall(encode_request(Command.SET_SPEED, float("nan"), 1))
        assert s.recv(2) == b"\x00\x00"
        s.sendall(encode_request(Command.SET_SPEED, -5, 1))
        assert s.recv(2) == b"\x00\x00"
        s.sendall(encode_request(Command.MOVE_CIRCULAR, *[0, 0, 0, 1, 0, 0, 0] * 2))
        assert s.recv(2) == b"\x00\x00"  # no circle through coincident points
        s.sendall(encode_request(Command.GET_POSE))
        assert s.recv(30) == b"\x00\x01" + struct.pack(">7f", 0, 0, 0, 1, 0, 0, 0)


def test_sim_refuses_no_move_for_where_it_goes(controller):
    with raw(controller) as s:
        s.sendall(encode_request(Command.MOVE_LINEAR, 5000, -5000, 9000, 0, 1, 0, 0))
        assert s.recv(2) == b"\x00\x01"
    assert controller.pose.tolist() == [5000, -5000, 9000, 0, 1, 0, 0]


def test_sim_reassembles_a_request_written_byte_by_byte(controller):
    with raw(controller) as s:
        for b in encode_request(Command.MOVE_LINEAR, 7, 8, 9, 1, 0, 0, 0):
            s.sendall(bytes([b]))
            time.sleep(0.001)
        assert s.recv(2) == b"\x00\x01"
        s.sendall(encode_request(Command.CLOSE))
        assert recv_all(s) == b""  # close has no reply; the server hangs up
    assert controller.pose.tolist() == [7, 8, 9, 1, 0, 0, 0]


def test_sim_get_info_without_terminator_like_the_cri_server(limits):
    with SimulatedAbbController(time_scale=0, terminate_info=False) as sim:
        with raw(sim) as s:
            s.sendall(encode_request(Command.GET_INFO))
            time.sleep(0.1)
            assert s.recv(200) == b"\x00\x01" + sim.info.encode()
        with connect(sim, limits, info_idle=0.05) as robot:
            assert robot.get_info() == sim.info


def test_sim_serves_clients_one_after_another(controller, limits):
    first = connect(controller, limits)
    waiting = []
    second = threading.Thread(target=lambda: waiting.append(connect(controller, limits)))
    second.start()
    second.join(0.3)
    assert not waiting  # the second connection waits while the first is served
    first.close()
    second.join(2)
    assert len(waiting) == 1 and waiting[0].connected
    waiting[0].close()


def test_sim_rejects_bad_configuration():
    with pytest.raises(ValueError, match="time_scale"):
        SimulatedAbbController(time_scale=-1)
    with pytest.raises(ValueError, match="printable ASCII"):
        SimulatedAbbController(info="x" * 81)
    sim = SimulatedAbbController().start()
    with pytest.raises(RuntimeError, match="already running"):
        sim.start()
    sim.stop()


def test_limits_are_checked_in_the_work_frame_not_the_base_frame(controller):
    limits = WorkspaceLimits([-10, -10, 0], [10, 10, 20], 20, 20)
    with connect(controller, limits, work_frame=[500, 0, 200, 0, 0, 0]) as robot:
        robot.move_linear([5, 5, 5, 0, 0, 0])  # base (505, 5, 205)
        with pytest.raises(UnsafeMoveError):
            robot.move_linear([505, 5, 205, 0, 0, 0])
    assert controller.pose[:3] == pytest.approx([505, 5, 205], abs=1e-4)


def test_reconnecting_waits_for_a_move_the_dropped_connection_left_running(limits):
    with SimulatedAbbController(time_scale=1.0) as sim:
        robot = connect(sim, limits, timeout=0.2, move_timeout=0.3)
        robot.set_speed(50, 50)
        with pytest.raises(RobotConnectionError, match="timed out"):
            robot.move_linear([0, 0, 40, 0, 0, 0])  # 0.8 s, longer than move_timeout
        robot.move_timeout = 5.0
        robot.reconnect()  # its first reply comes after the move, beyond `timeout`
        assert robot.pose == pytest.approx([0, 0, 40, 0, 0, 0], abs=1e-4)
        robot.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_joint_angles_are_unsafe_moves(controller, limits, bad):
    with connect(controller, limits, joint_limits=JointLimits([-90] * 6, [90] * 6)) as robot:
        sent = len(controller.history)
        with pytest.raises(UnsafeMoveError, match="finite"):
            robot.move_joints([0, bad, 0, 0, 0, 0])
        assert len(controller.history) == sent
    with pytest.raises(UnsafeMoveError, match="finite"):
        JointLimits([-90] * 6, [90] * 6).check([0, 0, 0, 0, -bad, 0])


def test_an_unsafe_target_on_a_fresh_connection_sends_nothing(controller, limits):
    robot = connect(controller, limits)
    sent = len(controller.history)
    with pytest.raises(UnsafeMoveError, match="z = 150 mm is above"):
        robot.move_linear([0, 0, 150, 0, 0, 0])
    with pytest.raises(UnsafeMoveError, match="above"):
        robot.move_circular([0, 0, 10, 0, 0, 0], [0, 0, 150, 0, 0, 0])
    assert len(controller.history) == sent  # not even a GET_POSE
    controller.inject(Fault.DROP)
    with pytest.raises(RobotConnectionError):
        robot.get_info()
    # a broken link: the refusal is still the safety check's, not the link's
    with pytest.raises(UnsafeMoveError, match="z = 150 mm is above"):
        robot.move_linear([0, 0, 150, 0, 0, 0])
    robot.close()


def test_reconnect_restores_the_speed_and_zone_of_a_new_connection(controller, limits):
    robot = connect(controller, limits)
    robot.set_speed(40, 30)
    robot.set_zone(2.0, 3.0, 0.5)
    assert controller.speed == (40.0, 30.0) and controller.zone == (False, 2.0, 3.0, 0.5)
    robot.reconnect()
    assert controller.speed == (20.0, 20.0) and controller.zone == (True, 0, 0, 0)
    assert (robot.linear_speed, robot.angular_speed) == (20.0, 20.0)
    robot.close()
