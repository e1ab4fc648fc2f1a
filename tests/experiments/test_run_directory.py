"""Run directories: one process at a time, checked before written, atomic, and refused cleanly."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from activetouch.errors import (
    ActiveTouchError,
    ConfigurationError,
    RunDirectoryBusy,
    RunDirectoryError,
)
from activetouch.experiments.learning import learn, learning_config, load_config
from activetouch.experiments.run_directory import RunDirectory, write_atomically
from activetouch.experiments.task_spec import TaskSpec
from activetouch.search import XNES, Bounds, optimise
from activetouch.search.trial_log import TrialLogError

ROOT = Path(__file__).resolve().parents[2]
SPEC = TaskSpec("curvature", {"c": 0.1})


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


def test_a_second_process_is_refused_while_the_first_holds_the_directory(tmp_path):
    """Two real processes: the holder keeps the lock until it dies, however it dies."""
    directory = tmp_path / "run"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                f"""
                import sys
                from activetouch.experiments.run_directory import RunDirectory
                with RunDirectory({str(directory)!r}).hold({{"seed": 0}}):
                    print("held", flush=True)
                    sys.stdin.read()
                """
            ),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        before = snapshot(directory)
        with pytest.raises(RunDirectoryBusy, match="in use by another process"):
            with RunDirectory(directory).hold({"seed": 0}):
                pass
        assert snapshot(directory) == before
    finally:
        holder.kill()
        holder.wait(60)
    with RunDirectory(directory).hold({"seed": 0}):  # the kernel released the lock of the dead
        assert load_config(directory) == {"seed": 0}


def test_the_directory_appears_with_its_config_and_is_never_empty(tmp_path):
    directory = tmp_path / "a" / "run"
    with RunDirectory(directory).hold({"seed": 3}):
        assert json.loads((directory / "config.json").read_text()) == {"seed": 3}
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["run"]  # no staging left
    assert sorted(p.name for p in directory.iterdir()) == [".lock", "config.json"]


def test_a_config_of_another_run_is_refused_with_the_differing_keys_only(tmp_path):
    config = learning_config(SPEC, "xnes", trials=3, runs=1, evaluate=100)
    with RunDirectory(tmp_path).hold(config):
        pass
    before = snapshot(tmp_path)
    other = {**config, "trials": 4, "options": {"popsize": 8}}
    with pytest.raises(RunDirectoryError) as error:
        with RunDirectory(tmp_path).hold(other):
            pass
    message = str(error.value)
    assert "trials (directory: 3, given: 4)" in message
    assert "options.popsize (directory: absent, given: 8)" in message
    assert "task_arguments" not in message and len(message) < 300
    assert snapshot(tmp_path) == before


def test_a_corrupt_config_names_its_file(tmp_path):
    (tmp_path / "config.json").write_text('{"task": "curvature", ')
    with pytest.raises(RunDirectoryError, match=f"{tmp_path / 'config.json'} is corrupt"):
        load_config(tmp_path)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"optimiser": "bayes-ucb", "options": {"kernel": "rbf"}}, "kernel must be one of"),
        ({"optimiser": "bayes-ucb", "options": {"kappa": "abc"}}, "kappa"),
        ({"optimiser": "bayes-ucb", "init": 0}, "init must be an integer >= 2"),
        ({"optimiser": "xnes", "options": {"nonsense": 1}}, "nonsense"),
        ({"optimiser": "newton"}, "unknown optimiser"),
        ({"optimiser": "xnes", "seed": -1}, "seed must be an integer >= 0"),
    ],
)
def test_a_bad_run_writes_nothing(tmp_path, kwargs, message):
    out = tmp_path / "run"
    kwargs = {"trials": 40, "runs": 1, "evaluate": 100, "progress": False, **kwargs}
    with pytest.raises(ConfigurationError, match=message):
        learn(SPEC, out=out, **kwargs)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_failed_resume_leaves_every_file_as_it_was(tmp_path):
    """A garbage line in run 1's log: before, summary.json was rewritten with run 0 only."""
    args = {"trials": 3, "runs": 2, "evaluate": 200, "progress": False}
    learn(SPEC, "xnes", tmp_path, **args)
    log = tmp_path / "run-01.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join([lines[0], "garbage\n", *lines[2:]]))
    before = snapshot(tmp_path)
    with pytest.raises(TrialLogError, match="line 2 is corrupt"):
        learn(SPEC, "xnes", tmp_path, **args)
    assert snapshot(tmp_path) == before


def test_a_finished_run_is_not_evaluated_again_on_resume(tmp_path):
    args = {"trials": 3, "runs": 2, "evaluate": 200, "progress": False}
    first = learn(SPEC, "xnes", tmp_path, **args)
    before = snapshot(tmp_path)
    again = learn(SPEC, "xnes", tmp_path, **args)
    assert again.to_dict() == first.to_dict()
    assert snapshot(tmp_path) == before


def test_a_config_only_directory_starts_cleanly(tmp_path):
    """What a kill right after the directory appears leaves: it resumes from trial 0."""
    args = {"trials": 3, "runs": 1, "evaluate": 200, "progress": False}
    config = learning_config(SPEC, "xnes", **{k: v for k, v in args.items() if k != "progress"})
    with RunDirectory(tmp_path / "run").hold(config):
        pass
    summary = learn(SPEC, "xnes", tmp_path / "run", **args)
    assert [r.trials for r in summary.runs] == [3]


def test_a_log_is_not_continued_on_another_objective(tmp_path):
    """Same bounds, other objective: before, the search carried on silently."""
    box = Bounds([-1.0, -1.0], [1.0, 1.0])
    log = tmp_path / "run.jsonl"
    optimise(Bowl(0.3), XNES(box, rng=0), trials=2, log=log)
    before = log.read_bytes()
    with pytest.raises(TrialLogError, match=r"objective \(log: \"Bowl\(0.3\)\""):
        optimise(Bowl(-0.5), XNES(box, rng=0), trials=4, log=log)
    assert log.read_bytes() == before
    assert optimise(Bowl(0.3), XNES(box, rng=0), trials=4, log=log).trials == 4


class Bowl:
    def __init__(self, centre):
        self.centre = centre

    def __repr__(self):
        return f"Bowl({self.centre})"

    def __call__(self, theta, rng):
        return -float(((theta - self.centre) ** 2).sum())


def test_the_errors_are_the_projects_and_still_value_errors():
    for cls in (ConfigurationError, RunDirectoryError, TrialLogError):
        assert issubclass(cls, ActiveTouchError) and issubclass(cls, ValueError)
    assert issubclass(RunDirectoryBusy, OSError)


def test_atomic_writes_leave_the_old_file_if_the_write_fails(tmp_path):
    path = write_atomically(tmp_path / "a.json", "old")

    class Unwritable:
        def __str__(self):
            raise RuntimeError("disk full")

    with pytest.raises(TypeError):
        write_atomically(path, Unwritable())
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
