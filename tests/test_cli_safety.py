"""The ``activetouch`` command as a fault tester uses it: locks, interrupts, refusals, messages.

The processes here are real; waits poll for a condition (up to a generous
deadline) and never assume how fast the machine is.
"""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from activetouch import __version__
from activetouch.cli import main

ROOT = Path(__file__).resolve().parents[1]


def env():
    """The test session's environment (its dataset cache), read when a process starts."""
    return {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}


FOREVER = ["--optimiser", "xnes", "--trials", "1000000", "--evaluate", "100", "--no-progress"]


def cli(cwd, *args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "activetouch.cli", *args],
        capture_output=True,
        text=True,
        env=env(),
        timeout=timeout,
        cwd=cwd,
    )


def start(cwd, *args):
    return subprocess.Popen(
        [sys.executable, "-m", "activetouch.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env(),
        cwd=cwd,
        start_new_session=True,
    )


def poll(condition, timeout=240.0, every=0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(every)
    return condition()


def trials_in(log: Path) -> int:
    return max(0, len(log.read_bytes().splitlines()) - 1) if log.is_file() else 0


def children(pid: int) -> set[int]:
    """Live processes whose parent is ``pid``."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                found.add(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert "Traceback" not in stderr, stderr
    errors = [line for line in lines if "error" in line]
    assert len(errors) == 1, stderr
    return errors[0]


@pytest.fixture
def running(tmp_path):
    """A ``learn`` that would run for days, once its first trial is logged; killed at the end."""
    procs = []

    def run(*args, logs=("run-00.jsonl",)):
        proc = start(tmp_path, "learn", "curvature", *FOREVER, "--out", "run", *args)
        procs.append(proc)
        assert poll(
            lambda: (
                proc.poll() is not None
                or all(trials_in(tmp_path / "run" / log) >= 1 for log in logs)
            )
        ), "no trial was logged"
        assert proc.poll() is None, proc.communicate()
        return proc

    yield run
    for proc in procs:  # the whole group: orphaned workers would hold the pipes open
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=120)


def test_a_second_resume_while_the_first_runs_is_refused_in_one_line(tmp_path, running):
    """Before: no lock, and two processes wrote run-00.jsonl at once (duplicated trials)."""
    first = running("--runs", "1")
    second = cli(tmp_path, "learn", "--resume", "run", "--no-progress")
    assert second.returncode == 2
    assert "run is in use by another process" in one_error_line(second.stderr)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    lines = (tmp_path / "run" / "run-00.jsonl").read_text().splitlines()
    trials = [json.loads(line)["trial"] for line in lines[1:]]
    assert trials == list(range(len(trials)))  # nothing written twice


def test_sigint_with_workers_stops_promptly_and_says_how_to_resume(tmp_path, running):
    """Before: SIGINT waited for every trial of every run (here: a million)."""
    proc = running("--runs", "2", "--workers", "2", logs=("run-00.jsonl", "run-01.jsonl"))
    workers = children(proc.pid)
    assert workers
    proc.send_signal(signal.SIGINT)
    assert poll(lambda: proc.poll() is not None, timeout=120), "SIGINT did not stop the run"
    _, err = proc.communicate()
    assert proc.returncode == 130
    assert "continue with: activetouch learn --resume run" in err
    assert "Traceback" not in err
    assert poll(lambda: not any(alive(w) for w in workers), timeout=60)


def test_kill_9_of_the_main_process_takes_its_workers_with_it(tmp_path, running):
    """Before: the workers and the resource tracker ran on, orphaned."""
    proc = running("--runs", "2", "--workers", "2", logs=("run-00.jsonl", "run-01.jsonl"))
    workers = children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert poll(lambda: not any(alive(w) for w in workers), timeout=60), "orphaned workers"


def test_a_kill_as_soon_as_the_directory_appears_leaves_a_resumable_run(tmp_path):
    """Before: the directory was made first and config.json seconds later."""
    args = ["--optimiser", "xnes", "--trials", "2", "--runs", "1", "--evaluate", "100"]
    proc = start(tmp_path, "learn", "curvature", *args, "--no-progress", "--out", "run")
    try:
        assert poll(lambda: (tmp_path / "run").exists() or proc.poll() is not None, every=0.002)
        assert (tmp_path / "run" / "config.json").is_file()
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
    assert main(["learn", "--resume", str(tmp_path / "run"), "--no-progress"]) == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["learn", "curvature", "--optimiser", "xnes", "--workers", "0"], "--workers: must be"),
        (["learn", "curvature", "--optimiser", "xnes", "--workers", "-2"], "--workers: must be"),
        (["learn", "curvature", "--optimiser", "xnes", "--seed", "-1"], "--seed: must be"),
        (["learn", "curvature", "--optimiser", "xnes", "--brute-force", "abc"], "a grid is TxF"),
        (["learn", "curvature", "--optimiser", "bayes-ucb", "--init", "0"], "--init: must be"),
        (["learn", "curvature", "--optimiser", "xnes", "--init", "8"], "--init is the initial"),
        (["learn", "contour", "--optimiser", "xnes", "--c", "0.2"], "contour takes --weights"),
        (["learn", "curvature", "--optimiser", "xnes", "--weights", "1,1,1"], "contour task's"),
        (["learn", "curvature", "--optimiser", "xnes", "--c", "1e308"], "--c must be > 0 and <="),
        (["learn", "curvature", "--optimiser", "bayes-ucb", "--option", "kappa=abc"], "kappa"),
        (["learn", "curvature", "--optimiser", "xnes", "--option", "nonsense=1"], "nonsense"),
        (["learn", "curvature", "--optimiser", "xnes", "--out", "FILE"], "is a file, not a dir"),
        (["learn", "--resume", "FILE"], "is a file, not a run directory"),
        (["sim-abb", "--port", "-1"], "--port: must be an integer in 0..65535"),
        (["sim-abb", "--port", "70000"], "--port: must be an integer in 0..65535"),
        (["surface", "curvature", "--grid", "100000x100000"], "at most 2,000,000 are run"),
        (["learn", "curvature", "--online", "--optimiser", "xnes", "--train", "MAT"],
         "is a MATLAB file, not a tap dataset"),
    ],
)  # fmt: skip
def test_bad_input_gets_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys, args, message):
    """In process (the subprocess path is the other tests'): exit status 2 and one line."""
    (tmp_path / "file").write_text("not a directory")
    (tmp_path / "tacData.mat").write_bytes(b"MATLAB 5.0 MAT-file, Platform: GLNXA64" + bytes(90))
    args = ["file" if a == "FILE" else "tacData.mat" if a == "MAT" else a for a in args]
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            status = main(args)
        except SystemExit as exc:  # argparse's own errors
            status = exc.code
    stderr = capsys.readouterr().err
    assert status == 2
    assert message in one_error_line(stderr)
    assert "Warning" not in stderr and not caught, [str(w.message) for w in caught]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "tacData.mat"]


def test_resume_refuses_what_its_directory_fixes(tmp_path):
    """Before: a task, optimiser or --trials given with --resume was silently ignored."""
    assert main(["learn", "curvature", "--optimiser", "xnes", "--trials", "2", "--runs", "1",
                 "--evaluate", "100", "--no-progress", "--out", str(tmp_path)]) == 0  # fmt: skip
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    for extra in (["orientation"], ["--optimiser", "snes"], ["--trials", "5"], ["--c", "0.1"]):
        result = cli(tmp_path, "learn", *extra, "--resume", ".", "--no-progress")
        assert result.returncode == 2
        assert "fixed by the run being resumed" in one_error_line(result.stderr)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_config_mismatch_names_the_keys_in_a_short_line(tmp_path, capsys):
    common = ["learn", "curvature", "--optimiser", "xnes", "--runs", "1", "--evaluate", "100"]
    assert main([*common, "--trials", "2", "--no-progress", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main([*common, "--trials", "3", "--no-progress", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "trials (directory: 2, given: 3)" in err and len(err) < 300, err


def test_a_corrupt_config_is_named(tmp_path, capsys):
    (tmp_path / "config.json").write_text("{not json")
    assert main(["learn", "--resume", str(tmp_path)]) == 2
    assert f"{tmp_path / 'config.json'} is corrupt" in capsys.readouterr().err


def test_an_unwritable_cache_names_activetouch_cache(tmp_path, capsys, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("ACTIVETOUCH_CACHE", str(tmp_path / "file" / "cache"))
    args = ["learn", "curvature", "--optimiser", "xnes", "--data-seed", "98765"]
    assert main([*args, "--out", str(tmp_path / "run"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "set ACTIVETOUCH_CACHE to a writable directory" in err, err
    assert not (tmp_path / "run").exists()


def test_version_and_debug(tmp_path):
    assert cli(tmp_path, "--version").stdout.strip() == f"activetouch {__version__}"
    debug = cli(tmp_path, "learn", "--resume", "nowhere", "--debug")
    assert debug.returncode != 0 and "Traceback" in debug.stderr
    assert "RunDirectoryError" in debug.stderr


def test_a_bug_is_not_hidden_as_a_one_line_error(monkeypatch):
    """Only the project's own errors are one line; a plain ValueError is a bug to see."""
    from activetouch.cli import sim_abb as module

    def broken(args):
        raise ValueError("a bug")

    monkeypatch.setattr(module, "run", broken)
    with pytest.raises(ValueError, match="a bug"):
        main(["sim-abb"])


def test_a_trial_log_warning_is_one_clean_line(tmp_path):
    common = ["learn", "curvature", "--optimiser", "xnes", "--trials", "2", "--runs", "1",
              "--evaluate", "100", "--no-progress", "--out", "run"]  # fmt: skip
    assert cli(tmp_path, *common).returncode == 0
    log = tmp_path / "run" / "run-00.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:-1]) + lines[-1][:20])  # a torn last line
    (tmp_path / "run" / "summary.json").unlink()
    result = cli(tmp_path, "learn", "--resume", "run", "--no-progress")
    assert result.returncode == 0, result.stderr
    warning = [line for line in result.stderr.splitlines() if "warning" in line.lower()]
    assert len(warning) == 1 and warning[0].startswith("activetouch learn: warning: ")
    assert "warnings.warn" not in result.stderr and "TrialLogWarning" not in result.stderr


def test_learn_progress_is_labelled_by_run(tmp_path):
    args = ["learn", "curvature", "--optimiser", "xnes", "--trials", "2", "--runs", "2"]
    result = cli(tmp_path, *args, "--evaluate", "100", "--out", "run")
    assert result.returncode == 0
    assert "run 1/2" in result.stderr and "run 2/2" in result.stderr
    assert "4/4" in result.stderr  # one bar over every trial of every run


def test_progress_with_workers_counts_the_trials(tmp_path):
    args = ["learn", "curvature", "--optimiser", "xnes", "--trials", "3", "--runs", "2"]
    result = cli(tmp_path, *args, "--evaluate", "100", "--workers", "2", "--out", "run")
    assert result.returncode == 0, result.stderr
    assert "6/6" in result.stderr and "2/2 runs done" in result.stderr


def test_a_damaged_tap_file_stops_collect_before_the_arm_moves(tmp_path, monkeypatch):
    from activetouch.experiments import collection
    from activetouch.hardware.collect_checkpoint import CheckpointError
    from activetouch.hardware.tactip import TacTipCamera
    from activetouch.tasks.sim_rig import simulated_rig

    out = tmp_path / "train.npz"
    options = dict(positions=[-20.0, -19.6], classes=[0], time_scale=0.2, progress=False)
    real, calls = TacTipCamera.tap, []

    def tap(self, robot, pose, depth):
        calls.append(pose)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(self, robot, pose, depth)

    monkeypatch.setattr(TacTipCamera, "tap", tap)
    with pytest.raises(KeyboardInterrupt):
        collection.collect_dataset("curvature", simulated_rig(), out, "sim", "sim", **options)
    site = collection.partial_path(out) / "site-000000.npz"
    np.save(site.with_suffix(".npy"), np.array([object()], dtype=object), allow_pickle=True)
    site.write_bytes(site.with_suffix(".npy").read_bytes())
    site.with_suffix(".npy").unlink()
    opened = []
    monkeypatch.setattr(collection, "open_rig", lambda *a, **k: opened.append(a))
    with pytest.raises(CheckpointError, match=r"site-000000\.npz is damaged") as error:
        collection.collect_dataset("curvature", simulated_rig(), out, "sim", "sim", **options)
    assert "allow_pickle" not in str(error.value) and opened == []
