"""The edge task, refitted on another TacTip's data set (simulated) and on the real taps."""

import pickle

import numpy as np
import pytest
from bristol_sets import REAL_ROWS

from activetouch.datasets import PinDisplacements
from activetouch.datasets.embedding import PoseEmbedding
from activetouch.datasets.pose_error import pose_scores
from activetouch.estimators.tap_noise import TapNoiseLikelihood
from activetouch.experiments import TaskSpec, make_task
from activetouch.tasks.agents import NeuralConfig
from activetouch.tasks.edge import EdgeTask

FAST = NeuralConfig(hidden_sizes=(16,), max_iterations=300)


def _embedding(cache, epochs=30):
    return PoseEmbedding(PinDisplacements(), ("pose_2", "pose_6"), {"pose_6": 360.0},
                         epochs=epochs, cache=cache)  # fmt: skip


@pytest.fixture(scope="module")
def sim_task(sim_edge, tmp_path_factory):
    cache = tmp_path_factory.mktemp("edge-cache")
    # the defaults: an embedding of position, angle and depth, each tap's noise from the last two
    return make_task("edge", folder=sim_edge, seed=0, cache=cache, training=FAST)


def test_another_tactip_refits_without_code_changes(sim_task):
    """91 pins, 320 x 240 frames, column image_name: the same code fits and estimates."""
    task = sim_task
    test = task.recordings[1]
    assert task.recordings[0].layout.n_pins == 91 and len(test) == 80
    assert task.features(task.data.test).shape == (80, 4) and task.model_dims == 3
    assert isinstance(task.tap_model, TapNoiseLikelihood)
    s = task.single_tap()
    scores = pose_scores(s["position"], s["angle"], test.label("pose_2"), test.label("pose_6"))
    chance = pose_scores(np.zeros(len(test)), np.zeros(len(test)), test.label("pose_2"),
                         test.label("pose_6"))  # fmt: skip
    # 320 training taps of a simulated edge: far better than chance (3 mm, 90 degrees)
    assert scores["angle_mae"] < 20.0 < chance["angle_mae"]
    assert scores["position_mae"] < 1.0 < chance["position_mae"]


def test_episodes_returns_and_surface(sim_task):
    task = sim_task
    rng = np.random.default_rng(0)
    ep = task.episode([0.6, 0.0], rng)
    assert 1 <= ep.taps <= task.max_steps
    assert task.episode_return(ep) == pytest.approx(-(task.c * ep.taps + (not task.correct(ep))))
    r = task.batch(
        np.array([[0.6, 0.0], [0.9, 2.0]]), [[np.random.default_rng(i)] * 2 for i in range(2)]
    )
    assert r.shape == (2, 2) and np.all(r <= -task.c)
    surf = task.surface([0.5, 0.9], [-2.0, 2.0], 2, rng)
    assert surf.mean.shape == (2, 2)
    curve = task.per_tap([0.9, 0.0], 3, rng, taps=4)
    assert curve["angle_error"].shape == (3, 4)
    with pytest.raises(ValueError, match="outside the bounds"):
        task.policy([1.5, 0.0])


def test_registered_and_picklable(sim_edge, tmp_path):
    spec = TaskSpec("edge", {"folder": str(sim_edge), "rows": slice(0, 200)})
    assert pickle.loads(pickle.dumps(spec)).name == "edge"
    with pytest.raises(ValueError, match="estimator must be"):
        make_task("edge", folder=sim_edge, estimator="grid", rows=slice(0, 100), cache=tmp_path,
                  training=FAST, features=_embedding(tmp_path, epochs=2))  # fmt: skip


def test_real_taps_one_tap_beats_the_baselines(real_edge):
    """A fifth of the real taps (800 train, 200 replayed): one tap's posterior mean."""
    task = make_task("edge", folder=real_edge, rows=REAL_ROWS, seed=0,
                     training=NeuralConfig(hidden_sizes=(32,), max_iterations=500))  # fmt: skip
    test = task.recordings[1]
    s = task.single_tap()
    scores = pose_scores(s["position"], s["angle"], test.label("pose_2"), test.label("pose_6"))
    # on 4,000 training taps: 0.19 mm, 2.5 degrees; with 800, still better than 5-NN on 4,000
    assert scores["position_mae"] < 0.33
    assert scores["angle_mae"] < 5.0
    assert scores["class_within_one"] > 0.9


@pytest.fixture(scope="module")
def real_task_seed1(real_edge):
    return make_task("edge", folder=real_edge, seed=1)


@pytest.mark.slow
def test_real_taps_acceptance(real_task_seed1):
    """Issue 15's acceptance on a split of the real session (seed 1; tuned on seed 0)."""
    task = real_task_seed1
    test = task.recordings[1]
    s = task.single_tap()
    one = pose_scores(s["position"], s["angle"], test.label("pose_2"), test.label("pose_6"))
    assert one["angle_mae"] <= 4.5 and one["position_mae"] <= 0.33
    out = task.per_tap([0.99, 0.0], 200, np.random.default_rng(0), taps=3)
    assert np.mean(np.abs(out["class_offset"][:, 2]) <= 1) >= 0.99
    particle = EdgeTask(*task.recordings, estimator="particle")
    out = particle.per_tap([0.99, 0.0], 100, np.random.default_rng(0), taps=3)
    assert np.abs(out["angle_error"][:, 2]).mean() <= 2.5


@pytest.mark.slow
def test_real_taps_three_taps_class_exact(real_task_seed1):
    """Issue 15's 85%: measured 87.2% on split seed 1 (89.0% on seed 0, 89.7% on seed 2)."""
    out = real_task_seed1.per_tap([0.99, 0.0], 1000, np.random.default_rng(101), taps=3)
    assert np.mean(out["class_offset"][:, 2] == 0) >= 0.85
