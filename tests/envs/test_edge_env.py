"""``activetouch/Edge-v0``: the perception environment over the real TacTip's edge task.

The real taps are read from the shared data (skipped without them), a fifth
of them as the edge task's own tests and tutorial 8 read them, so that the
session's dataset cache processes the frames once.
"""

import numpy as np
import pytest
from driving import drive

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from activetouch.data import DatasetError  # noqa: E402
from activetouch.envs import ENV_IDS, FocalTaskView, PerceptionEnv  # noqa: E402
from activetouch.tasks.agents import NeuralConfig  # noqa: E402
from activetouch.tasks.edge import EdgeTask, default_folder  # noqa: E402

EDGE = "activetouch/Edge-v0"
ROWS = slice(0, None, 5)
"""Every fifth real tap (800 trained on, 200 replayed), as tests/datasets/test_edge_task.py."""
TRAINING = NeuralConfig(hidden_sizes=(32,), max_iterations=500)


@pytest.fixture(scope="module")
def edge_env():
    folder = default_folder()
    if not folder.is_dir():
        pytest.skip(
            f"the real TacTip edge taps are not at {folder} "
            "(../shared from the project root, or set ACTIVETOUCH_SHARED)"
        )
    return gym.make(EDGE, render_mode="rgb_array", folder=folder, rows=ROWS, seed=0,
                    training=TRAINING)  # fmt: skip


def test_edge_is_registered_without_reading_the_data(tmp_path):
    """The id is there on import; its data are read on make, with the task's own error."""
    assert EDGE in ENV_IDS and EDGE in gym.registry
    with pytest.raises(DatasetError, match="missing"):
        gym.make(EDGE, folder=tmp_path / "missing")


def test_a_non_task_is_refused_naming_what_it_lacks():
    with pytest.raises(TypeError, match="lacks world, agent"):
        FocalTaskView.of(object())


def test_edge_env_passes_gymnasiums_checker(edge_env):
    env = edge_env.unwrapped
    assert isinstance(env, PerceptionEnv) and isinstance(env.view.task, EdgeTask)
    check_env(env)
    assert env.render().shape == (256, 512, 3)


def test_decisions_are_scored_by_angle_class(edge_env):
    correct = edge_env.unwrapped.view.correct
    assert correct(5.0, {"angle": 9.9}) and correct(-175.0, {"angle": 185.0})
    assert not correct(5.0, {"angle": 10.1})


def test_episode_return_equals_the_edge_tasks_for_the_active_focal_decisions(edge_env):
    env = edge_env.unwrapped
    task = env.view.task
    lo, hi = task.param_bounds
    taps = []
    for theta in ([0.9, (lo[1] + hi[1]) / 2], [0.99, lo[1] + 1.0], [0.6, hi[1]]):
        policy = task.policy(theta)
        for seed in range(8):
            rewards, info = drive(env, policy, seed)
            episode = task.episode(theta, np.random.default_rng(seed))
            expected = task.episode_return(episode)
            assert info["taps"] == episode.taps == len(rewards)
            assert info["correct"] == task.correct(episode)
            assert info["decision"] == episode.decision.estimate["angle"]
            assert info["episode_return"] == expected  # exactly: the task's own formula
            assert sum(rewards) == pytest.approx(expected, rel=1e-12)
            taps.append(episode.taps)
    assert max(taps) > 2  # the moves were exercised, not only one-tap decisions
