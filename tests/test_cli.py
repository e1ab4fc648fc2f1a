"""The ``activetouch`` command: arguments, learning runs, executors, kill and resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from activetouch.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args, timeout=300, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "activetouch.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        cwd=cwd or ROOT,
    )


def without_wall_time(path: Path) -> dict:
    summary = json.loads((path / "summary.json").read_text())
    summary["runs"] = [{k: v for k, v in r.items() if k != "wall_time"} for r in summary["runs"]]
    return summary


@pytest.mark.parametrize(
    "args, message",
    [
        (["learn", "juggling", "--optimiser", "xnes"], "invalid choice: 'juggling'"),
        (["learn", "curvature", "--optimiser", "newton"], "unknown optimiser 'newton'"),
        (["learn", "curvature", "--optimiser", "xnes", "--c", "0"], "--c must be > 0"),
        (
            ["learn", "curvature", "--optimiser", "bayes-ucb", "--trials", "20"],
            "--trials (20) must be at least --init (36)",
        ),
        (
            ["learn", "curvature", "--optimiser", "xnes", "--out", "/proc/nope"],
            "cannot write to output directory /proc/nope",
        ),
        (["learn", "--resume", "/nonexistent/run"], "has no config.json"),
        (["surface", "curvature", "--grid", "20by40"], "a grid is TxF"),
        (["learn", "contour", "--optimiser", "xnes", "--weights", "1,2"], "--weights must be"),
        (["learn", "curvature", "--optimiser", "xnes", "--option", "popsize"], "KEY=VALUE"),
        (
            ["learn", "curvature", "--optimiser", "bayes-ucb", "--option", "kernel=rbf"],
            "kernel must be one of 'se', 'matern52', 'nn'; got 'rbf'",
        ),
    ],
)
def test_bad_arguments_give_one_line_and_no_traceback(args, message, tmp_path):
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode != 0
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len([line for line in result.stderr.splitlines() if "error" in line]) == 1
    # before: kernel=rbf left runs/curvature-bayes-ucb/config.json (in the repository root)
    assert list(tmp_path.iterdir()) == []


def test_help_explains_the_commands():
    result = run_cli("learn", "--help")
    assert result.returncode == 0
    for word in ("--optimiser", "--trials", "--resume", "--scheduler", "trial log"):
        assert word in result.stdout


def test_workers_and_dask_scheduler_give_the_same_summary(tmp_path):
    from dask.distributed import LocalCluster

    common = [
        "learn",
        "curvature",
        "--optimiser",
        "xnes",
        "--trials",
        "3",
        "--runs",
        "2",
        "--evaluate",
        "500",
        "--no-progress",
    ]
    assert main([*common, "--out", str(tmp_path / "local")]) == 0
    assert main([*common, "--workers", "2", "--out", str(tmp_path / "pool")]) == 0
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert (
            main(
                [*common, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask")]
            )
            == 0
        )
    local = without_wall_time(tmp_path / "local")
    assert without_wall_time(tmp_path / "pool") == local
    assert without_wall_time(tmp_path / "dask") == local


def test_sigkill_then_resume_ends_with_the_uninterrupted_summary(tmp_path):
    common = [
        "learn",
        "curvature",
        "--optimiser",
        "bayes-ucb",
        "--trials",
        "20",
        "--init",
        "8",
        "--runs",
        "2",
        "--evaluate",
        "2000",
        "--no-progress",
    ]
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "activetouch.cli", *common, "--out", str(killed)],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    log = killed / "run-00.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if log.is_file() and len(log.read_text().splitlines()) >= 12:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (killed / "run-01.jsonl").exists()
    assert main(["learn", "--resume", str(killed), "--no-progress"]) == 0
    assert main([*common, "--out", str(tmp_path / "whole")]) == 0
    assert without_wall_time(killed) == without_wall_time(tmp_path / "whole")
    trials = [json.loads(line)["trial"] for line in log.read_text().splitlines()[1:]]
    assert trials == list(range(20))  # nothing lost, nothing repeated


def test_optimiser_options_reach_the_optimiser(tmp_path):
    args = ["learn", "curvature", "--optimiser", "bayes-ucb", "--trials", "10", "--init", "8"]
    args += ["--runs", "1", "--evaluate", "500", "--option", "kernel=nn", "--option", "kappa=1.5"]
    assert main([*args, "--out", str(tmp_path), "--no-progress"]) == 0
    header = json.loads((tmp_path / "run-00.jsonl").read_text().splitlines()[0])
    options = header["optimiser"]["options"]
    assert options["kernel"] == "nn" and options["kappa"] == 1.5


def test_surface_command(tmp_path):
    assert (
        main(
            [
                "surface",
                "curvature",
                "--grid",
                "4x5",
                "--samples",
                "50",
                "--refine",
                "2",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "brute_force.json").read_text())
    assert len(data["mean"]) == 4 and len(data["mean"][0]) == 5
    assert (tmp_path / "surface.png").stat().st_size > 5000
