import numpy as np
import pytest

from activetouch.hardware import UnsafeMoveError, WorkspaceLimits
from activetouch.hardware.collect import Protocol, TapSite, collect
from activetouch.hardware.sim import Cylinder, Disk, Scene, SimulatedRobot, SimulatedTacTip
from activetouch.tasks.protocols import curvature_protocol, orientation_protocol


def test_curvature_protocol_matches_the_dissertation():
    p = curvature_protocol([np.zeros(6), [150.0, 0, 0, 0, 0, 0]])
    assert len(p) == 800
    labels = p.labels()
    pos = labels["position"][:400]
    assert pos.min() == pytest.approx(-40.0) and pos.max() == pytest.approx(-0.1)
    np.testing.assert_allclose(np.diff(pos), 0.1, atol=1e-9)
    assert set(labels["object"]) == {0.0, 1.0}
    poses = p.poses()
    np.testing.assert_allclose(poses[200, :3], [0, 0, 0], atol=1e-9)  # -20 mm is over the axis
    np.testing.assert_allclose(poses[600, :3], [150, 0, 0], atol=1e-9)


def test_orientation_protocol_rotates_and_steps_across_the_edge():
    p = orientation_protocol([54.0, 0, 0, 0, 0, 0])
    assert len(p) == 36 * 40
    labels = p.labels()
    assert sorted(set(labels["angle"])) == list(np.arange(0.0, 360.0, 10.0))
    poses = p.poses()
    first = poses[:40]
    np.testing.assert_allclose(first[:, 0], 44.0 + np.arange(40) * 0.5)  # 10 mm inside to outside
    assert np.all(np.abs(poses[:, 5]) <= 180.0)
    # angle 0 means the tangent points along +x in the sensor frame: rz = 90 for a +x normal
    assert poses[0, 5] == pytest.approx(90.0)


def test_collect_with_the_simulated_rig_labels_every_tap():
    scene = Scene([Cylinder(15.0), Cylinder(35.0, axis_x=150.0)])
    poses = [np.zeros(6), np.array([150.0, 0, 0, 0, 0, 0])]
    protocol = curvature_protocol(poses, offsets=[-5.0, 0.0, 5.0])
    limits = WorkspaceLimits([-50, -50, -10], [300, 50, 50], 100.0, 90.0)
    robot = SimulatedRobot(limits, pose=[0, 0, 40, 0, 0, 0])
    ds = collect(robot, SimulatedTacTip(scene, rng=0), protocol, progress=False)
    assert ds.taps.shape == (6, 15, 127, 2)
    np.testing.assert_array_equal(ds.label("object"), [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(ds.label("position"), [-25, -20, -15] * 2)
    assert ds.metadata["protocol"] == "curvature" and ds.metadata["sensor"] == "SimulatedTacTip"
    # approach, press, release and retreat for each tap
    assert len(robot.trajectory) == 1 + 6 * 5
    assert robot.trajectory[-1][2] == pytest.approx(5.0)
    # the taps over the axis press harder on the flatter cylinder's wider contact
    mags = np.linalg.norm(ds.displacements()[:, 7], axis=2).sum(axis=1)
    assert mags[4] > mags[1]


def test_collection_stops_at_an_unsafe_site():
    limits = WorkspaceLimits([-50, -50, -10], [50, 50, 50], 100.0, 90.0)
    robot = SimulatedRobot(limits, pose=[0, 0, 40, 0, 0, 0])
    protocol = curvature_protocol([np.zeros(6)], offsets=[0.0, 80.0])
    with pytest.raises(UnsafeMoveError, match="x = 80"):
        collect(robot, SimulatedTacTip(Disk(54.0), rng=0), protocol, progress=False)


def test_protocol_validation():
    with pytest.raises(ValueError, match="at least one"):
        Protocol("p", ())
    a = TapSite(np.zeros(6), {"object": 0.0})
    b = TapSite(np.zeros(6), {"angle": 0.0})
    with pytest.raises(ValueError, match="same label"):
        Protocol("p", (a, b))
