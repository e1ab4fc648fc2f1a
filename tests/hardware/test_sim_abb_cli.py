"""`activetouch sim-abb`: the simulated controller from the command line."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from activetouch.hardware import AbbRobot, WorkspaceLimits

ROOT = Path(__file__).resolve().parents[2]


def start(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "activetouch.cli", "sim-abb", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
    )


def test_sim_abb_serves_the_client_and_stops_on_ctrl_c():
    proc = start("--port", "0", "--time-scale", "0")
    try:
        line = proc.stdout.readline()
        assert line.startswith("simulated ABB controller listening on 127.0.0.1:"), line
        port = int(line.split("127.0.0.1:")[1].split()[0])
        limits = WorkspaceLimits([-50, -50, 0], [50, 50, 50], 20, 20)
        with AbbRobot("127.0.0.1", port, limits=limits) as robot:
            robot.move_linear([5, 6, 7, 0, 0, 0])
            assert robot.pose == pytest.approx([5, 6, 7, 0, 0, 0], abs=1e-4)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "stopped" in out


def test_sim_abb_reports_a_port_in_use():
    first = start("--port", "0")
    try:
        port = first.stdout.readline().split("127.0.0.1:")[1].split()[0]
        second = start("--port", port)
        _, err = second.communicate(timeout=60)
        assert second.returncode == 2
        assert f"activetouch sim-abb: error: cannot listen on 127.0.0.1:{port}" in err
    finally:
        first.kill()
        first.communicate()
