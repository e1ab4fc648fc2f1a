"""The rig file: every field checked, errors that name the field, addresses and camera sources."""

import ast
import copy
import json
from pathlib import Path

import numpy as np
import pytest

import activetouch.hardware
from activetouch.hardware import UnsafeMoveError
from activetouch.hardware.rig import RigConfig, RigConfigError, RobotAddress, parse_camera_source
from activetouch.tasks.benches import CurvatureBench, OrientationBench, read_curvature_bench
from activetouch.tasks.datasets import curvature_scene, orientation_scene
from activetouch.tasks.registry import bench_schemas, task_names
from activetouch.tasks.sim_rig import simulated_rig

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "rig-example.json"


@pytest.fixture
def example():
    return json.loads(EXAMPLE.read_text())


def test_the_shipped_example_validates_and_every_protocol_site_is_reachable():
    config = RigConfig.load(EXAMPLE)
    assert config.robot.address == "abb://192.168.125.1:5000"
    assert config.camera.source == 0 and config.camera.processing.bbox == (115, 10, 535, 430)
    assert config.camera.detector.min_area == 30.0  # given; the rest are PinDetector defaults
    assert config.robot.limits.keep_out.radius == 10.0
    for task in ("curvature", "orientation"):
        protocol = config.bench(task).protocol()
        assert len(protocol) == (2000 if task == "curvature" else 1440)
        config.robot.check_sites(protocol.poses(), protocol.depth, protocol.clearance)


def test_the_example_in_the_hardware_docs_is_the_shipped_file():
    text = (EXAMPLE.parent / "hardware.md").read_text()
    block = text.split("```json\n", 1)[1].split("```", 1)[0]
    assert json.loads(block) == json.loads(EXAMPLE.read_text())


def test_to_dict_round_trips_and_the_digest_ignores_the_connection(example):
    config = RigConfig.from_dict(example)
    data = config.to_dict()
    assert RigConfig.from_dict(json.loads(json.dumps(data))).to_dict() == data
    moved = copy.deepcopy(example)
    moved["robot"]["address"], moved["camera"]["source"] = "abb://10.0.0.7:6000", "tap.avi"
    assert RigConfig.from_dict(moved).digest() == config.digest()
    moved["curvature"]["depth"] = 3.0
    assert RigConfig.from_dict(moved).digest() != config.digest()


def edit(data, path, value):
    data = copy.deepcopy(data)
    *parents, key = path.split(".")
    node = data
    for p in parents:
        node = node[p]
    if value is KeyError:
        del node[key]
    else:
        node[key] = value
    return data


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("robot.limits", KeyError, "robot.limits is required"),
        ("robot.limits.max_linear_speed", KeyError, "robot.limits.max_linear_speed is required"),
        ("robot.limits.angle_low", KeyError, "robot.limits.angle_low is required"),
        ("robot.safe_pose", KeyError, "robot.safe_pose is required"),
        ("robot.tcp", KeyError, "robot.tcp is required"),
        ("robot.tap_speed", KeyError, "robot.tap_speed is required"),
        ("robot.safe_psoe", [0, 0, 50, 0, 0, 0], "robot has unknown field(s) safe_psoe"),
        ("robot.limits.low", [0, 0], "robot.limits.low must be the box's low corner"),
        ("robot.limits.high", [1, 2, "3"], "robot.limits.high must be the box's high corner"),
        ("robot.limits.max_linear_speed", -5, "robot.limits.max_linear_speed must be"),
        ("robot.limits.max_angular_speed", True, "robot.limits.max_angular_speed must be"),
        ("robot.limits.high", [630, 30, -9], "robot.limits workspace needs low < high"),
        ("robot.safe_pose", [0, 0, 90, 0, 0, 0], "robot.safe_pose is outside the limits"),
        ("robot.travel_height", 70, "robot.travel_height 70 mm is outside"),
        ("robot.tap_speed", [80, 10], "robot.tap_speed breaks the limits: linear speed 80"),
        ("robot.address", "tcp://x:1", "robot.address must be abb://HOST:PORT"),
        ("robot.euler", "xxy", "robot.euler must be an Euler sequence"),
        ("robot.limits.keep_out.radius", 0, "robot.limits.keep_out.radius must be"),
        ("camera.frames", 1, "camera.frames must be at least 2"),
        ("camera.processing.threshold", [60, 5], "camera.processing threshold is (odd block"),
        ("camera.detector.min_aera", 3, "camera.detector has unknown field(s) min_aera"),
        ("curvature.diameters", [30, 40], "curvature diameters needs one positive diameter"),
        ("curvature.axis_poses", [[0, 0, 0]], "curvature.axis_poses must be a list of"),
        ("orientation.depth", 0, "orientation.depth must be a press depth"),
        ("lights", {"on": True}, "the rig has unknown field(s) lights"),
        ("robot.travel_height", 3, "robot.travel_height, 3 mm, is below the curvature bench's"),
        ("robot.safe_pose", [0, 0, 4, 0, 0, 0], "robot.safe_pose's z, 4 mm, is below the"),
    ],
)
def test_a_bad_field_is_named_in_one_line(example, path, value, message):
    with pytest.raises(RigConfigError) as err:
        RigConfig.from_dict(edit(example, path, value), source="rig.json")
    text = str(err.value)
    assert text.startswith("rig.json: ") and message in text, text
    assert "\n" not in text


def test_files_that_are_not_rig_files(tmp_path):
    with pytest.raises(RigConfigError, match="cannot read the rig file"):
        RigConfig.load(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{robot: 1}")
    with pytest.raises(RigConfigError, match=r"bad\.json: not valid JSON"):
        RigConfig.load(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(RigConfigError, match="the rig must be a JSON object"):
        RigConfig.load(tmp_path / "list.json")


def test_a_task_without_its_bench(example):
    config = RigConfig.from_dict(edit(example, "orientation", KeyError), source="rig.json")
    with pytest.raises(RigConfigError, match=r"rig\.json has no 'orientation' section"):
        config.bench("orientation")
    with pytest.raises(RigConfigError, match="not 'contour'"):
        config.bench("contour")


@pytest.mark.parametrize(
    "text, host, port",
    [
        ("abb://192.168.125.1:5000", "192.168.125.1", 5000),
        ("abb://robot.lab", "robot.lab", 5000),
        ("abb://[fe80::1]:6001", "fe80::1", 6001),
        ("sim", None, None),
    ],
)
def test_robot_addresses(text, host, port):
    address = RobotAddress.parse(text)
    assert (address.host, address.port) == (host, port)
    assert RobotAddress.parse(str(address)) == address


@pytest.mark.parametrize(
    "text",
    [
        "192.168.125.1:5000",
        "tcp://host:5000",
        "abb://",
        "abb://host:99999",
        "abb://host:0",
        "abb://host:50a",
        "abb://host:5000/x",
        "abb://user@host:5000",
        "simulated",
    ],
)
def test_bad_robot_addresses(text):
    with pytest.raises(RigConfigError, match="a robot address is abb://HOST:PORT or sim"):
        RobotAddress.parse(text)


def test_camera_sources():
    assert parse_camera_source("2") == 2 and parse_camera_source(1) == 1
    assert parse_camera_source("sim") == "sim" and parse_camera_source("a/b.avi") == "a/b.avi"
    for bad in ("", -1, True):
        with pytest.raises(RigConfigError):
            parse_camera_source(bad)


def test_the_built_in_simulated_rig_is_the_offline_bench():
    config = simulated_rig()
    scene, poses = curvature_scene()
    x = np.linspace(-40, 640, 3401)
    np.testing.assert_array_equal(
        config.bench("curvature").scene().height(x, 0.0), scene.height(x, 0.0)
    )
    np.testing.assert_array_equal(np.stack(config.bench("curvature").axis_poses), np.stack(poses))
    disk, edge = orientation_scene()
    grid = np.meshgrid(np.linspace(-60, 60, 121), np.linspace(-60, 60, 121))
    np.testing.assert_array_equal(
        config.bench("orientation").scene().height(*grid), disk.height(*grid)
    )
    np.testing.assert_array_equal(config.bench("orientation").edge_pose, edge)
    for task in ("curvature", "orientation"):
        protocol = config.bench(task).protocol()
        config.robot.check_sites(protocol.poses(), protocol.depth, protocol.clearance)


def test_check_sites_names_the_site_and_the_pose_that_is_unsafe():
    robot = simulated_rig().robot
    robot.check_sites([[0, 0, 0, 0, 0, 0]], depth=5, clearance=5)
    with pytest.raises(UnsafeMoveError, match=r"tap site 1 .* press pose .* z = -11 mm"):
        robot.check_sites([[0, 0, 0, 0, 0, 0], [5, 0, -1, 0, 0, 0]], depth=10, clearance=5)
    with pytest.raises(UnsafeMoveError, match=r"approach pose .* z = 55 mm"):
        robot.check_sites([[0, 0, 45, 0, 0, 0]], depth=5, clearance=10)


def test_the_benches_are_the_sections_the_task_definitions_name(example):
    config = RigConfig.from_dict(example)
    assert list(config.benches) == list(bench_schemas()) == ["curvature", "orientation"]
    assert isinstance(config.bench("curvature"), CurvatureBench)
    assert isinstance(config.bench("orientation"), OrientationBench)


def test_a_rig_read_with_a_users_bench_schema(example):
    schemas = {"shelf": read_curvature_bench}
    data = {"robot": example["robot"], "camera": example["camera"], "shelf": example["curvature"]}
    config = RigConfig.from_dict(data, schemas=schemas)
    assert list(config.benches) == ["shelf"]
    assert len(config.bench("shelf").protocol()) == 2000
    assert RigConfig.from_dict(config.to_dict(), schemas=schemas).digest() == config.digest()
    with pytest.raises(RigConfigError, match=r"unknown field\(s\) curvature, orientation"):
        RigConfig.from_dict(example, source="rig.json", schemas=schemas)


def test_hardware_holds_no_task_names():
    names = set(task_names())
    found = []
    for path in sorted((Path(activetouch.hardware.__file__).parent).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value in names:
                found.append(f"{path.name}:{node.lineno} {node.value!r}")
    assert found == []
