"""Thread limits: results do not depend on OPENBLAS_NUM_THREADS, killed and resumed or not."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from threadpoolctl import threadpool_info

from activetouch.threads import limited_threads

ROOT = Path(__file__).resolve().parents[1]
# the README's `learn` command, small: with 16 and more points the GP's BLAS calls were
# threaded, and an unset OPENBLAS_NUM_THREADS moved the recommendations from trial 20
LEARN = [
    *("learn", "curvature", "--optimiser", "bayes-ucb", "--trials", "26", "--init", "16"),
    *("--runs", "1", "--c", "0.1", "--evaluate", "200", "--no-progress"),
]


def learn(out, threads, *extra):
    """Start the command in a subprocess, with OPENBLAS_NUM_THREADS = ``threads`` (None: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env["PYTHONPATH"] = str(ROOT)
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = str(threads)
    command = [*LEARN, "--out", str(out)] if not extra else list(extra)
    return subprocess.Popen(
        [sys.executable, "-m", "activetouch.cli", *command],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(proc):
    _, err = proc.communicate(timeout=400)
    assert proc.returncode == 0, err


def trial_log(out):
    """The run's trial log without its wall-clock timing."""
    lines = (out / "run-00.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines[1:]]
    for r in records:
        r.pop("timing")
    return json.loads(lines[0]), records


def test_limited_threads_limits_blas_and_torch_and_restores_them():
    before_blas = [p["num_threads"] for p in threadpool_info()]
    before_torch = torch.get_num_threads()
    with limited_threads(1):
        assert {p["num_threads"] for p in threadpool_info()} == {1}
        assert torch.get_num_threads() == 1
    assert [p["num_threads"] for p in threadpool_info()] == before_blas
    assert torch.get_num_threads() == before_torch
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        with limited_threads(0):
            pass


def test_learn_gives_the_same_trial_log_whatever_openblas_threads(tmp_path):
    # an uninterrupted run with OPENBLAS_NUM_THREADS unset, one with 1, and one killed
    # with 2 threads and resumed with 1: every trial log is the same, bit for bit
    unset, one, killed = tmp_path / "unset", tmp_path / "one", tmp_path / "killed"
    finish(learn(unset, None))
    reference = trial_log(unset)
    assert len(reference[1]) == 26
    finish(learn(one, 1))
    assert trial_log(one) == reference
    proc = learn(killed, 2)
    log = killed / "run-00.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if log.is_file() and len(log.read_text().splitlines()) >= 19:  # past the design
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(log.read_text().splitlines()) - 1
    assert 16 < done < 26
    finish(learn(killed, 1, "learn", "--resume", str(killed), "--no-progress"))
    assert trial_log(killed) == reference
    summaries = [json.loads((d / "summary.json").read_text()) for d in (unset, killed)]
    returns = [[r["estimated_return"] for r in s["runs"]] for s in summaries]
    np.testing.assert_array_equal(returns[0], returns[1])
