"""WorkspaceLimits, KeepOutCylinder and the Robot template methods (robot.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from activetouch.hardware import KeepOutCylinder, Robot, UnsafeMoveError, WorkspaceLimits, as_pose


class RecordingRobot(Robot):
    """Records what reaches the hooks: the checks must run before them."""

    def __init__(self, limits, pose=(0, 0, 0, 0, 0, 0)):
        super().__init__(limits)
        self._pose = as_pose(pose)
        self.sent = []

    def _read_pose(self):
        return self._pose

    def _move_linear(self, pose):
        self.sent.append(("move", pose.copy()))
        self._pose = pose

    def _set_speed(self, linear, angular):
        self.sent.append(("speed", (linear, angular)))


LIMITS = WorkspaceLimits([-50, -40, -10], [50, 40, 60], 40.0, 30.0, [-20, -20, -180], [20, 20, 180])


def test_as_pose_pads_positions_and_rejects_bad_input():
    assert as_pose([1, 2, 3]).tolist() == [1, 2, 3, 0, 0, 0]
    with pytest.raises(ValueError, match="6 values"):
        as_pose([1, 2, 3, 4])
    with pytest.raises(ValueError, match="finite"):
        as_pose([0, 0, np.nan, 0, 0, 0])


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        ([-51, 0, 0, 0, 0, 0], "x = -51 mm is below the workspace limit x >= -50 mm"),
        ([0, 41, 0, 0, 0, 0], "y = 41 mm is above the workspace limit y <= 40 mm"),
        ([0, 0, 61, 0, 0, 0], "z = 61 mm is above"),
        ([0, 0, 0, 21, 0, 0], "rx = 21 deg is above"),
        ([0, 0, 0, 0, -20.5, 0], "ry = -20.5 deg is below"),
    ],
)
def test_check_pose_names_the_limit_it_breaks(pose, message):
    with pytest.raises(UnsafeMoveError, match=message):
        LIMITS.check_pose(pose)


def test_check_pose_accepts_the_boundary():
    assert LIMITS.check_pose([50, -40, 60, 20, -20, 180]).tolist() == [50, -40, 60, 20, -20, 180]


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(low=[0, 0, 0], high=[0, 1, 1]),
        dict(low=[0, 0], high=[1, 1]),
        dict(low=[0, 0, -np.inf], high=[1, 1, 1]),
        dict(max_linear_speed=0.0),
        dict(max_angular_speed=np.nan),
        dict(angle_low=[0, 0, 0], angle_high=[1, 1, 0]),
    ],
)
def test_limits_reject_bad_configuration(kwargs):
    args = dict(low=[0, 0, 0], high=[1, 1, 1], max_linear_speed=1.0, max_angular_speed=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError):
        WorkspaceLimits(**args)


def test_check_speed():
    assert LIMITS.check_speed(40, 30) == (40.0, 30.0)
    with pytest.raises(UnsafeMoveError, match="linear speed 41 mm/s exceeds the limit of 40"):
        LIMITS.check_speed(41, 1)
    with pytest.raises(UnsafeMoveError, match="angular speed 31 deg/s exceeds"):
        LIMITS.check_speed(1, 31)
    with pytest.raises(UnsafeMoveError, match="positive"):
        LIMITS.check_speed(0, 1)


def test_keep_out_cylinder_path_distance():
    cyl = KeepOutCylinder((0.0, 0.0), 10.0, z_min=0.0, z_max=20.0)
    # a segment passing 5 mm from the axis, inside the height range
    assert cyl.path_distance(np.array([-30.0, 5, 10]), np.array([30.0, 5, 10])) == pytest.approx(5)
    # the same segment above the cylinder never meets it
    assert cyl.path_distance(np.array([-30.0, 5, 30]), np.array([30.0, 5, 30])) == np.inf
    # a descending segment reaches the height range only near its end
    d = cyl.path_distance(np.array([0.0, 0, 100]), np.array([40.0, 0, 20]))
    assert d == pytest.approx(40.0)
    with pytest.raises(ValueError):
        KeepOutCylinder((0, 0), 0.0)


def test_check_move_refuses_paths_through_the_keep_out_cylinder():
    limits = WorkspaceLimits(
        [-50, -50, 0], [50, 50, 50], 10, 10, keep_out=KeepOutCylinder((0, 0), 5.0, 0, 30)
    )
    with pytest.raises(UnsafeMoveError, match="enters the keep-out cylinder"):
        limits.check_move([-20, 0, 10, 0, 0, 0], [20, 0, 10, 0, 0, 0])
    # over the top is fine
    limits.check_move([-20, 0, 40, 0, 0, 0], [20, 0, 40, 0, 0, 0])


def test_robot_requires_limits():
    with pytest.raises(TypeError, match="limits are not optional"):
        RecordingRobot(None)


def test_template_methods_check_before_the_hooks():
    r = RecordingRobot(LIMITS)
    assert (r.linear_speed, r.angular_speed) == (20.0, 20.0)
    r.move_linear([10, 0, 5, 0, 0, 0])
    r.set_speed(30, 10)
    with pytest.raises(UnsafeMoveError):
        r.move_linear([10, 0, 70, 0, 0, 0])
    with pytest.raises(UnsafeMoveError):
        r.set_speed(100, 10)
    assert [kind for kind, _ in r.sent] == ["move", "speed"]
    assert r.sent[0][1].tolist() == [10, 0, 5, 0, 0, 0]
    assert (r.linear_speed, r.angular_speed) == (30.0, 10.0)
    # a refused move does not become the start of the next path check
    assert r._last_target.tolist() == [10, 0, 5, 0, 0, 0]


def test_template_path_check_starts_from_the_last_target():
    limits = WorkspaceLimits(
        [-50, -50, 0], [50, 50, 50], 10, 10, keep_out=KeepOutCylinder((0, 0), 5.0, 0, 30)
    )
    r = RecordingRobot(limits, pose=[-20, 0, 10, 0, 0, 0])
    with pytest.raises(UnsafeMoveError, match="keep-out"):
        r.move_linear([20, 0, 10, 0, 0, 0])  # start read from the robot's pose
    r.move_linear([-20, 0, 40, 0, 0, 0])
    r.move_linear([20, 0, 40, 0, 0, 0])
    with pytest.raises(UnsafeMoveError, match="keep-out"):
        r.move_linear([-20, 0, 10, 0, 0, 0])  # would clip the cylinder from (20, 0, 40)
    assert len(r.sent) == 2


def test_robot_context_manager_closes():
    closed = []

    class Closing(RecordingRobot):
        def close(self):
            closed.append(True)

    with Closing(LIMITS):
        pass
    assert closed == [True]


coords = st.floats(-200, 200, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(coords, min_size=6, max_size=6))
def test_check_pose_accepts_exactly_the_inside(pose):
    p = np.array(pose)
    inside = bool(
        np.all(p[:3] >= LIMITS.low)
        and np.all(p[:3] <= LIMITS.high)
        and np.all(p[3:] >= LIMITS.angle_low)
        and np.all(p[3:] <= LIMITS.angle_high)
    )
    try:
        LIMITS.check_pose(p)
        accepted = True
    except UnsafeMoveError:
        accepted = False
    assert accepted == inside


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_poses_are_unsafe_moves(bad):
    pose = [0, 0, 10, 0, 0, 0]
    pose[2] = bad
    with pytest.raises(UnsafeMoveError, match="finite"):
        as_pose(pose)
    robot = RecordingRobot(LIMITS)
    with pytest.raises(UnsafeMoveError, match="finite"):
        robot.move_linear(pose)
    assert robot.sent == []


class PoseCountingRobot(RecordingRobot):
    """Counts the pose reads, which a real arm answers over the link."""

    reads = 0

    def _read_pose(self):
        self.reads += 1
        return super()._read_pose()


def test_a_target_outside_the_box_is_refused_before_the_pose_is_read():
    robot = PoseCountingRobot(LIMITS)
    with pytest.raises(UnsafeMoveError, match="z = 90 mm is above"):
        robot.move_linear([0, 0, 90, 0, 0, 0])
    assert robot.reads == 0 and robot.sent == []
    robot.move_linear([0, 0, 10, 0, 0, 0])  # the keep-out path check still needs a start
    assert robot.reads == 1
