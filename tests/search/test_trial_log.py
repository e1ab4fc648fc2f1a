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
from search_toys import FailAfter, NoisyBowl, assert_same_result

from activetouch.search import (
    SNES,
    XNES,
    BayesOpt,
    Bounds,
    TrialLog,
    TrialLogError,
    TrialLogWarning,
    benchmark,
    optimise,
)

BOX = Bounds([-1.0, -1.0], [1.0, 1.0])
HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def lines(path):
    return path.read_text().splitlines()


def test_log_layout(tmp_path):
    log = tmp_path / "sub" / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=0), trials=3, samples=2, log=log, seed=4)
    header, *records = (json.loads(line) for line in lines(log))
    assert header["format"] == "activetouch.search.trial-log" and header["version"] == 1
    assert header["optimiser"]["optimiser"] == "XNES" and header["seed"] == 4
    assert header["samples"] == 2 and len(header["initial_state"]) == 64
    assert [r["trial"] for r in records] == [0, 1, 2]
    rec = records[1]
    assert np.array(rec["thetas"]).shape == (6, 2) and np.array(rec["returns"]).shape == (6, 2)
    assert rec["seed"] == {"entropy": 4, "trial": 1}
    assert set(rec["timing"]) == {"ask", "evaluate", "tell", "at"}
    assert rec["state"]["iteration"] == 2


def test_resume_after_a_crash_equals_the_uninterrupted_run(tmp_path):
    log = tmp_path / "run.jsonl"
    full = optimise(NoisyBowl(), XNES(BOX, rng=1), trials=20, samples=2, seed=3)
    with pytest.raises(RuntimeError, match="simulated crash"):
        optimise(FailAfter(NoisyBowl(), 100), XNES(BOX, rng=1), 20, 2, log=log, seed=3)
    assert len(lines(log)) == 1 + 8  # 8 whole trials of 12 evaluations
    resumed = optimise(NoisyBowl(), XNES(BOX, rng=1), trials=20, samples=2, log=log, seed=3)
    assert_same_result(full, resumed)
    assert len(lines(log)) == 21


def test_resume_after_sigkill_equals_the_uninterrupted_run(tmp_path):
    log = tmp_path / "killed.jsonl"
    code = (
        "from search_toys import assert_same_result, SlowBowl\n"
        "from activetouch.search import SNES, Bounds, optimise\n"
        "opt = SNES(Bounds([-1.0, -1.0], [1.0, 1.0]), rng=7)\n"
        f"optimise(SlowBowl(0.004), opt, trials=150, samples=2, log={str(log)!r}, seed=11)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(HERE)])}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if log.exists() and len(log.read_bytes().splitlines()) > 20:
                break
            assert proc.poll() is None, "the run ended before it could be killed"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        proc.kill()
    done = len(log.read_bytes().splitlines()) - 1
    assert 20 <= done < 150
    with warnings.catch_warnings():
        # The kill may land in the middle of a line; that trial is then rerun.
        warnings.simplefilter("ignore", TrialLogWarning)
        resumed = optimise(NoisyBowl(), SNES(BOX, rng=7), trials=150, samples=2, log=log, seed=11)
    full = optimise(NoisyBowl(), SNES(BOX, rng=7), trials=150, samples=2, seed=11)
    assert_same_result(full, resumed)
    assert [json.loads(x)["trial"] for x in lines(log)[1:]] == list(range(150))


@pytest.mark.parametrize("tail", [b'{"trial": 10, "thetas": [[0.1', b"not json\n"])
def test_incomplete_last_line_is_reported_set_aside_and_skipped(tmp_path, tail):
    log = tmp_path / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=2), trials=10, log=log)
    with open(log, "ab") as f:
        f.write(tail)
    with pytest.warns(TrialLogWarning, match=rf"{log.name}: line 12 is incomplete"):
        resumed = optimise(NoisyBowl(), XNES(BOX, rng=2), trials=14, log=log)
    assert_same_result(optimise(NoisyBowl(), XNES(BOX, rng=2), trials=14), resumed)
    assert (tmp_path / "run.jsonl.corrupt").read_bytes() == tail
    assert [json.loads(x)["trial"] for x in lines(log)[1:]] == list(range(14))


def test_corrupt_middle_line_raises(tmp_path):
    log = tmp_path / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=2), trials=6, log=log)
    text = lines(log)
    text[4] = text[4][:-7]
    log.write_text("\n".join(text) + "\n")
    before = log.read_bytes()
    with pytest.raises(TrialLogError, match="line 5 is corrupt"):
        optimise(NoisyBowl(), XNES(BOX, rng=2), trials=8, log=log)
    assert log.read_bytes() == before  # nothing touched


def test_repeated_or_missing_trials_raise(tmp_path):
    log = tmp_path / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=2), trials=4, log=log)
    text = lines(log)
    log.write_text("\n".join([*text[:3], text[2], *text[3:]]) + "\n")
    with pytest.raises(TrialLogError, match="line 4 holds trial 1, expected 2"):
        optimise(NoisyBowl(), XNES(BOX, rng=2), trials=8, log=log)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"seed": 1}, "seed"),
        ({"samples": 2}, "samples"),
        ({"optimiser": XNES(BOX, rng=0, popsize=8)}, "optimiser"),
        ({"optimiser": XNES(Bounds([-1.0, -1.0], [1.0, 2.0]), rng=0)}, "optimiser"),
        ({"optimiser": SNES(BOX, rng=0)}, "optimiser"),
        ({"optimiser": XNES(BOX, rng=1)}, "initial_state"),
    ],
)
def test_a_log_of_another_configuration_is_refused(tmp_path, change, field):
    log = tmp_path / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=0), trials=3, log=log)
    before = log.read_bytes()
    kwargs = {"optimiser": XNES(BOX, rng=0), "trials": 5, "log": log, **change}
    with pytest.raises(TrialLogError, match=rf"different run configuration \({field}\b"):
        optimise(NoisyBowl(), **kwargs)
    assert log.read_bytes() == before


def test_a_longer_log_gives_its_prefix_without_evaluating(tmp_path):
    log = tmp_path / "run.jsonl"
    optimise(NoisyBowl(), XNES(BOX, rng=0), trials=9, log=log)
    short = optimise(FailAfter(NoisyBowl(), 0), XNES(BOX, rng=0), trials=5, log=log)
    assert_same_result(optimise(NoisyBowl(), XNES(BOX, rng=0), trials=5), short)


def test_header_only_and_empty_logs_start_from_scratch(tmp_path):
    log = tmp_path / "run.jsonl"
    with pytest.raises(RuntimeError):
        optimise(FailAfter(NoisyBowl(), 0), XNES(BOX, rng=0), trials=3, log=log)
    assert len(lines(log)) == 1
    r = optimise(NoisyBowl(), XNES(BOX, rng=0), trials=3, log=log)
    assert_same_result(optimise(NoisyBowl(), XNES(BOX, rng=0), trials=3), r)
    empty = tmp_path / "empty.jsonl"
    empty.write_bytes(b"")
    optimise(NoisyBowl(), XNES(BOX, rng=0), trials=2, log=empty)
    assert len(lines(empty)) == 3


def test_a_foreign_file_is_refused(tmp_path):
    log = tmp_path / "notes.jsonl"
    log.write_text('{"hello": 1}\n')
    with pytest.raises(TrialLogError, match="not an activetouch trial-log header"):
        optimise(NoisyBowl(), XNES(BOX, rng=0), trials=2, log=log)


@pytest.mark.parametrize("kernel", ["se", "nn"])
def test_bayesopt_resumes_exactly(tmp_path, kernel):
    f = benchmark("branin")
    log = tmp_path / "bo.jsonl"

    def bo():
        return BayesOpt(f.bounds, n_init=4, maxfun=200, kernel=kernel, rng=3)

    full = optimise(f, bo(), trials=9)
    with pytest.raises(RuntimeError):
        optimise(FailAfter(f, 6), bo(), trials=9, log=log)
    assert_same_result(full, optimise(f, bo(), trials=9, log=log))


def test_append_checks_the_sequence(tmp_path):
    header = {"optimiser": {}, "initial_state": "x", "seed": 0, "samples": 1}
    with TrialLog(tmp_path / "t.jsonl") as log:
        log.open(header)
        with pytest.raises(TrialLogError, match="expected trial 0, got 1"):
            log.append({"trial": 1, "thetas": [], "returns": [], "state": {}})
    with pytest.raises(TrialLogError, match="open"):
        TrialLog(tmp_path / "u.jsonl").append({"trial": 0})
