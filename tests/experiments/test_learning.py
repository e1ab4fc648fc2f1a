import json
import pickle

import numpy as np
import pytest

from activetouch.experiments import TaskSpec, brute_force_optimum, learn, make_task, plots
from activetouch.experiments.learning import load_config


@pytest.fixture(scope="module")
def spec():
    return TaskSpec("curvature", {"c": 0.1})


def without_wall_time(summary: dict) -> dict:
    runs = [{k: v for k, v in r.items() if k != "wall_time"} for r in summary["runs"]]
    return {**summary, "runs": runs}


def test_task_spec_is_small_to_pickle_and_builds_once(spec):
    blob = pickle.dumps(spec)
    assert len(blob) < 500
    again = pickle.loads(blob)
    assert again.task is spec.task
    assert repr(spec) == repr(spec.task)
    with pytest.raises(ValueError, match="unknown task"):
        make_task("juggling")


def test_learn_writes_logs_and_a_summary(spec, tmp_path):
    results = []
    summary = learn(
        spec,
        "xnes",
        tmp_path,
        trials=4,
        runs=2,
        seed=3,
        evaluate=500,
        progress=False,
        results=results,
    )
    assert len(summary.runs) == 2 and len(results) == 2
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["config"]["optimiser"] == "xnes" and data["config"]["runs"] == 2
    lo, hi = spec.task.param_bounds
    for r in data["runs"]:
        assert np.all(np.asarray(r["recommendation"]) >= lo) and np.all(
            np.asarray(r["recommendation"]) <= hi
        )
        assert r["trials"] == 4 and r["episodes"] == 4 * 6
        assert -5.1 < r["estimated_return"] < -0.1
        assert len((tmp_path / r["log"]).read_text().splitlines()) == 5  # header + 4 trials
    assert load_config(tmp_path)["seed"] == 3
    # the same call again resumes every run from its complete log: nothing changes
    again = learn(spec, "xnes", tmp_path, trials=4, runs=2, seed=3, evaluate=500, progress=False)
    assert without_wall_time(again.to_dict()) == without_wall_time(data)
    with pytest.raises(ValueError, match="different configuration"):
        learn(spec, "xnes", tmp_path, trials=5, runs=2, seed=3, evaluate=500, progress=False)
    for name, maker in (
        (
            "convergence.png",
            lambda p: plots.convergence(results[0], ["threshold", "focal_point"], p),
        ),
        ("runs.png", lambda p: plots.run_boxes({"xnes": summary}, p)),
    ):
        path = maker(tmp_path / name)
        assert path.stat().st_size > 5000 and path.with_suffix(".json").is_file()


def test_bad_learning_arguments(spec, tmp_path):
    with pytest.raises(ValueError, match="at least the initial design"):
        learn(spec, "bayes-ucb", tmp_path, trials=10, init=36)
    with pytest.raises(ValueError, match="unknown optimiser"):
        learn(spec, "gradient-descent", tmp_path / "x", trials=2)


def test_brute_force_optimum_is_reevaluated(spec):
    rng = np.random.default_rng(0)
    bf = brute_force_optimum(
        spec.task, ([0.1, 0.35, 0.9], [-30.0, -20.0]), 300, rng, refine=3, refine_samples=5000
    )
    assert bf.mean.shape == (3, 2)
    assert bf.theta.tolist() == [0.35, -20.0]
    assert abs(bf.value - bf.mean[1, 1]) < 0.06 and bf.value_se < 0.01
    d = bf.to_dict()
    assert d["theta"] == [0.35, -20.0] and len(d["mean"]) == 3


def test_within_counts_shortfalls_relative_to_the_optimum():
    from activetouch.experiments.brute_force import BruteForce

    grid = (np.zeros(1), np.zeros(1))
    bf = BruteForce(grid, np.zeros((1, 1)), np.zeros((1, 1)), 1, np.zeros(2), -0.2132, 0.0)
    # 5% of 0.2132 is 0.01066: -0.2238 is inside, -0.2239 outside; better returns count too
    r = [-0.2132, -0.2238, -0.2239, -0.1, -0.4]
    assert bf.within(r).tolist() == [True, True, False, True, False]
    assert bf.within(r, 0.1).tolist() == [True, True, True, True, False]
    with pytest.raises(ValueError, match="fraction"):
        bf.within(r, 0.0)
    with pytest.raises(ValueError, match="NaN"):
        bf.within([np.nan])


def test_response_surface_overlays_the_trials(tmp_path):
    from activetouch.search import Bounds
    from activetouch.search.bayesopt import BayesOpt

    bo = BayesOpt(Bounds([0.0, -40.0], [1.0, 0.0]), acquisition="ucb", n_init=9, rng=0)
    for _ in range(12):
        x = bo.ask()
        bo.tell(x, -((x[:, 0] - 0.4) ** 2) - ((x[:, 1] + 20.0) / 40.0) ** 2)
    grid = (np.linspace(0.0, 1.0, 5), np.linspace(-40.0, 0.0, 6))
    path = plots.response_surface(bo, grid, tmp_path / "gp.png")
    data = json.loads(path.with_suffix(".json").read_text())
    assert np.asarray(data["values"]).shape == (5, 6)
    np.testing.assert_allclose(data["points"], bo.X)
    np.testing.assert_allclose(data["mark"], bo.recommend())
    assert np.argmax(np.asarray(data["values"])[:, 3]) == 2  # the peak's threshold row, 0.5
