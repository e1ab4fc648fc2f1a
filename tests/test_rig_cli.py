"""``activetouch collect`` and ``learn --online`` end to end on the simulated rig.

The simulated rig is the real ABB client talking TCP to the simulated
controller, and the TacTip camera pipeline (render, detect, track) on frames
of the simulated tip at the controller's live pose. Its motion runs in real
time (scaled), so two online runs do not give identical returns: these tests
check what a rig session must guarantee instead (every trial logged once,
the arm back at its safe pose, errors in one line).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from activetouch.cli import main
from activetouch.data import TapDataset

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "rig-example.json"
SIM = ["--robot", "sim", "--camera", "sim", "--time-scale", "0.2"]
POSITIONS = "--positions=-21.2:-18.8:0.4"  # 7 positions, 0.4 mm apart: the filter's cells
SAFE_POSE = "the arm is at the safe pose [0.0, 0.0, 40.0] mm"


def cli(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "activetouch.cli", *args],
        env=env,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(condition, proc, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"gave up waiting (exit status {proc.poll()})")


@pytest.fixture(scope="module")
def train(tmp_path_factory):
    path = tmp_path_factory.mktemp("rig") / "train.npz"
    args = ["collect", "curvature", *SIM, POSITIONS, "--classes", "0,1", "--out", str(path)]
    assert main([*args, "--no-progress"]) == 0
    return path


def test_collect_writes_a_labelled_dataset_of_tracked_pins(train):
    ds = TapDataset.load(train)
    assert ds.taps.shape == (14, 15, 127, 2)
    np.testing.assert_array_equal(ds.label("object"), [0] * 7 + [1] * 7)
    np.testing.assert_allclose(ds.label("position"), np.tile(np.arange(-21.2, -18.7, 0.4), 2))
    meta = ds.metadata
    assert meta["task"] == "curvature" and meta["part"] == "train"
    assert meta["robot"] == "AbbRobot" and meta["sensor"] == "TacTipCamera"
    assert meta["robot_address"] == "sim" and meta["robot_info"].startswith("SIM-0001")
    assert meta["rig"]["robot"]["safe_pose"] == [0.0, 0.0, 40.0, 0.0, 0.0, 0.0]
    # The simulated camera films in real time, so how many frames a tap gets depends on the
    # scheduler (fewer on a loaded machine), and with it where the press falls among the 15
    # resampled frames and how many pins the tracker loses (longer jumps between frames).
    # Asserted: what holds for most taps however few frames each got.
    assert len(meta["lost_pins"]) == 14 and np.median(meta["lost_pins"]) <= 12
    reference = np.array(meta["reference_pins"])
    # taps start at rest and move the pins by several pixels at the bottom of the press
    assert np.median(np.abs(ds.taps[:, 0] - reference).max(axis=(1, 2))) < 1.0
    moved = np.linalg.norm(ds.taps - ds.taps[:, :1], axis=3).max(axis=2)  # (taps, frames)
    assert np.median(moved.max(axis=1)) > 8.0 and moved.max() < 20.0
    assert np.sum(moved.max(axis=1) > 4.0) >= 12
    # and come back up: deepest inside the tap, nearer rest than the bottom at its end
    assert 0 < np.median(moved.argmax(axis=1)) < 14
    assert np.median(moved[:, -1] / moved.max(axis=1)) < 0.5


def returns_and_trials(log):
    records = [json.loads(line) for line in log.read_text().splitlines()[1:]]
    return [r["trial"] for r in records], [v for r in records for row in r["returns"] for v in row]


def test_learn_online_runs_its_episodes_on_the_rig(train, tmp_path):
    out = tmp_path / "run"
    args = ["learn", "curvature", "--online", *SIM, "--train", str(train), "--out", str(out)]
    options = ["--optimiser", "reinforce", "--trials", "3", "--max-steps", "2", "--no-progress"]
    assert main([*args, *options]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["runs"] == 1 and config["evaluate"] == 10  # the online defaults
    assert config["task_arguments"]["online"]["train"] == str(train)
    assert json.loads((out / "connection.json").read_text()) == {
        "robot": "sim",
        "camera": "sim",
        "time_scale": 0.2,
    }
    trials, returns = returns_and_trials(out / "run-00.jsonl")
    assert trials == [0, 1, 2]
    # -(c T + e) with T = 1 or 2 taps: an episode's return counts its taps on the rig
    assert set(np.round(returns, 9)) <= {-0.1, -0.2, -1.1, -1.2}
    header = json.loads((out / "run-00.jsonl").read_text().splitlines()[0])
    assert "world=RigWorld(curvature, object=[0.0, 1.0]" in header["objective"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"][0]["trials"] == 3 and -1.2 <= summary["runs"][0]["estimated_return"]


def test_sigkill_then_resume_logs_every_trial_once(train, tmp_path):
    out = tmp_path / "killed"
    proc = cli(
        "learn", "curvature", "--online", *SIM, "--train", str(train), "--out", str(out),
        "--optimiser", "reinforce", "--trials", "6", "--max-steps", "2", "--evaluate", "2",
        "--no-progress",
    )  # fmt: skip
    log = out / "run-00.jsonl"
    try:
        wait_for(lambda: log.is_file() and len(log.read_text().splitlines()) >= 3, proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        proc.kill()
        proc.communicate()
    before = log.read_text().splitlines()
    assert 3 <= len(before) <= 6, "the run was not killed part way"
    assert main(["learn", "--resume", str(out), "--no-progress"]) == 0
    lines = log.read_text().splitlines()
    complete = [line for line in before if line.endswith("}")]
    assert lines[: len(complete)] == complete  # what was logged stays as it was
    trials, _ = returns_and_trials(log)
    assert trials == list(range(6))  # nothing lost, nothing repeated
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"][0]["trials"] == 6


def test_ctrl_c_returns_the_arm_to_the_safe_pose_and_the_same_command_continues(tmp_path):
    out = tmp_path / "data.npz"
    # fourteen sites, interrupted after two: slow enough to interrupt even on a loaded machine
    args = ["collect", "orientation", *SIM, "--positions=8:14:1", "--classes", "0,90"]
    proc = cli(*args, "--out", str(out), "--no-progress")
    partial = tmp_path / "data.npz.partial"
    try:
        wait_for(lambda: partial.is_dir() and len(list(partial.glob("site-*.npz"))) >= 2, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert SAFE_POSE in err and "the same command continues" in err
    kept = len(list(partial.glob("site-*.npz")))
    assert 2 <= kept < 14 and not out.exists()
    assert main([*args, "--out", str(out), "--no-progress"]) == 0
    ds = TapDataset.load(out)
    assert len(ds) == 14 and not partial.exists()
    np.testing.assert_array_equal(ds.label("angle"), [0] * 7 + [90] * 7)


@pytest.mark.parametrize(
    "args, message",
    [
        (["collect", "curvature", "--robot", "tcp://10.0.0.1:5000"], "a robot address is abb://"),
        (["collect", "curvature", "--robot", "abb://10.0.0.1:5000"], "needs --rig FILE"),
        (["collect", "curvature", "--rig", "RIG", "--robot", "abb://127.0.0.1:1", "--camera", "0"],
         "could not connect to the ABB controller at 127.0.0.1:1"),
        (["collect", "curvature", "--rig", "RIG", "--robot", "abb://127.0.0.1:1", "--camera",
          "sim"], "the simulated camera films the simulated robot only"),
        (["collect", "curvature", "--rig", "BAD", "--robot", "sim"], "robot.limits is required"),
        (["collect", "curvature", "--robot", "sim"], "give --camera INDEX"),
        (["collect", "curvature", *SIM, "--classes", "7"], "objects [7.0] are not on the bench"),
        (["collect", "curvature", *SIM, "--positions", "3:1:1"], "expected numbers a,b,c"),
        (["collect", "curvature", *SIM, "--positions=-70", "--classes", "0"],  # before moving
         "tap site 0 at [-50.0, 0.0, 0.0] mm: its approach pose is unsafe: target x = -50 mm"),
        (["collect", "curvature", "--robot", "sim", "--camera", "none.avi"], "no video file at"),
        (["collect", "curvature", *SIM[:4], "--time-scale", "0"], "--time-scale must be > 0"),
        (["learn", "curvature", "--online", "--optimiser", "xnes"], "--online needs --train"),
        (["learn", "curvature", "--optimiser", "xnes", "--robot", "sim"], "only with an online"),
        (["learn", "contour", "--online", "--optimiser", "xnes", "--train", "x.npz"],
         "online learning runs curvature and orientation"),
        (["learn", "curvature", "--online", "--optimiser", "xnes", "--train", "x.npz",
          "--workers", "2"], "no --workers"),
        (["learn", "curvature", "--online", "--optimiser", "xnes", "--train", "none.npz"],
         "no tap dataset at none.npz"),
    ],
)  # fmt: skip
def test_bad_rigs_and_addresses_give_one_line(args, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.json").write_text('{"robot": {}, "camera": {}}')
    args = [str(EXAMPLE) if a == "RIG" else "bad.json" if a == "BAD" else a for a in args]
    if args[0] == "collect":
        args += ["--out", "out.npz"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out.npz").exists()


def test_a_bad_rig_file_from_the_shell_has_no_traceback(tmp_path):
    (tmp_path / "rig.json").write_text('{"robot": {"limits": {"low": [0, 0, 0]}}, "camera": {}}')
    proc = cli("collect", "curvature", "--rig", str(tmp_path / "rig.json"), "--robot", "sim",
               "--camera", "sim", "--out", str(tmp_path / "x.npz"))  # fmt: skip
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.strip() == (
        f"activetouch collect: error: {tmp_path / 'rig.json'}: robot.limits.high is required: "
        "the box's high corner [x, y, z], mm"
    )
