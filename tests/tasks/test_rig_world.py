"""RigWorld: episodes whose taps the arm makes, and the perception tasks running on it."""

import numpy as np
import pytest

from activetouch.actions import Move
from activetouch.hardware import UnsafeMoveError, WorkspaceLimits
from activetouch.hardware.collect import collect
from activetouch.hardware.sim import SimulatedRobot, SimulatedTacTip
from activetouch.tasks.datasets import TaskData
from activetouch.tasks.perception import CurvatureTask, OrientationTask
from activetouch.tasks.replay import ReplayWorld
from activetouch.tasks.rig_world import RigWorld
from activetouch.tasks.sim_rig import simulated_rig

LIMITS = WorkspaceLimits([-40, -40, -10], [640, 40, 50], 100, 90, [-1, -1, -180], [1, 1, 180])


def features(tap):
    return (tap - tap[:1]).mean(axis=0).ravel()


class Travel:
    """Records the episodes' first approach poses and goes there."""

    def __init__(self, robot):
        self.robot, self.poses = robot, []

    def __call__(self, pose):
        self.poses.append(np.asarray(pose).copy())
        self.robot.move_linear(pose)


def world_for(task, positions, classes, seed=0):
    bench = simulated_rig().bench(task)
    robot = SimulatedRobot(LIMITS, pose=[0, 0, 40, 0, 0, 0])
    tip = SimulatedTacTip(bench.scene(), rng=seed)
    travel = Travel(robot)
    return RigWorld(robot, tip, bench, classes, positions, features, travel), robot, travel


def test_reset_draws_like_the_replay_world_and_taps_at_that_site():
    positions, classes = np.arange(-24.0, -15.5, 0.5), [0.0, 2.0, 4.0]
    world, robot, travel = world_for("curvature", positions, classes)
    replay = ReplayWorld(
        np.tile(positions, 3), np.repeat(classes, positions.size), np.zeros((3 * positions.size, 1))
    )
    for seed in range(8):
        world.reset(np.random.default_rng(seed))
        replay.reset(np.random.default_rng(seed))
        assert world.true_state == replay.true_state
        k, x = world.true_state["object"], world.true_state["position"]
        tap_pose = [150.0 * k + x + 20.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        approach = [tap_pose[0], 0.0, 5.0, 0.0, 0.0, 0.0]
        np.testing.assert_allclose(travel.poses[-1], approach)
        # down to the surface, press 5 mm, back, and up to the approach pose again
        np.testing.assert_allclose(
            robot.trajectory[-4:], [tap_pose, [*tap_pose[:2], -5, 0, 0, 0], tap_pose, approach]
        )


def test_moves_are_clipped_to_the_trained_range_and_made_at_the_clearance_height():
    world, robot, _ = world_for("orientation", np.arange(4.0, 16.5, 0.5), [0.0, 90.0])
    world.reset(np.random.default_rng(3))
    angle = world.true_state["angle"]
    start = world.true_state["position"]
    world.act(Move({"position": 2.0}))
    assert world.true_state == {"position": start + 2.0, "angle": angle}
    world.act(Move({"position": 100.0}))
    assert world.true_state["position"] == 16.0
    approach = robot.trajectory[-1]
    rz = (90.0 - angle + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(approach, [54.0 + 6.0, 0.0, 5.0, 0.0, 0.0, rz])
    world.act(Move({"position": -100.0}))
    assert world.true_state["position"] == 4.0
    with pytest.raises(RuntimeError, match="reset"):
        world_for("orientation", [1.0], [0.0])[0].act(Move({"position": 1.0}))


def test_an_unsafe_site_is_refused_before_the_arm_taps():
    bench = simulated_rig().bench("curvature")
    robot = SimulatedRobot(WorkspaceLimits([-40, -40, -3], [640, 40, 50], 100, 90), [0, 0, 40])
    world = RigWorld(robot, SimulatedTacTip(bench.scene(), rng=0), bench, [0], [-20.0], features)
    with pytest.raises(UnsafeMoveError, match="z = -5 mm is below"):
        world.reset(np.random.default_rng(0))
    assert np.all(np.array(robot.trajectory)[:, 2] >= 0)  # it never went down to press


@pytest.mark.parametrize("task_class", [CurvatureTask, OrientationTask])
def test_a_perception_task_runs_its_episodes_on_a_supplied_world(task_class):
    task = "curvature" if task_class is CurvatureTask else "orientation"
    bench = simulated_rig().bench(task)
    if task == "curvature":
        positions, classes, focal = np.arange(-22.0, -17.9, 0.4), [0.0, 1.0], -20.0
    else:
        positions, classes, focal = np.arange(6.0, 14.1, 0.5), [0.0, 90.0, 180.0], 10.0
    protocol = bench.protocol(positions, classes)
    robot = SimulatedRobot(LIMITS, pose=[0, 0, 40, 0, 0, 0])
    train = collect(robot, SimulatedTacTip(bench.scene(), rng=1), protocol, progress=False)
    world, robot, travel = world_for(task, train.label("position"), train.label(bench.what), 2)
    online = task_class(c=0.1, data=TaskData(train, None, None), world=world, max_steps=4)
    assert not online.vectorised and online.world is world
    assert repr(online).endswith(f"world={world!r})") and "RigWorld" in repr(online)
    returns = [online.objective([0.9, focal], np.random.default_rng(s)) for s in range(6)]
    assert len(travel.poses) == 6  # one trip to a start site per episode
    # each return is -(c T + e) with 1 <= T <= 4 taps and e in {0, 1} ...
    errors = [int(-r >= 1) for r in returns]
    taps = [round((-r - e) / 0.1) for r, e in zip(returns, errors, strict=True)]
    for r, t, e in zip(returns, taps, errors, strict=True):
        assert 1 <= t <= 4 and r == pytest.approx(-(0.1 * t + e))
    # ... and the arm pressed (5 mm below the surface) once per tap the returns count
    assert sum(abs(p[2] + 5.0) < 1e-9 for p in robot.trajectory) == sum(taps)
    assert sum(errors) <= 1  # right: the likelihood fitted on the taps knows the rig


def test_training_taps_that_leave_filter_cells_empty_are_refused():
    bench = simulated_rig().bench("curvature")
    robot = SimulatedRobot(LIMITS, pose=[0, 0, 40, 0, 0, 0])
    protocol = bench.protocol([-21.0, -20.0, -19.0], [0, 1])  # 1 mm apart, cells are 0.4 mm
    train = collect(robot, SimulatedTacTip(bench.scene(), rng=1), protocol, progress=False)
    with pytest.raises(ValueError, match=r"leave 3 position cell\(s\) of 0.4 mm empty"):
        CurvatureTask(data=TaskData(train, None, None), world=world_for("curvature", [-20], [0])[0])
