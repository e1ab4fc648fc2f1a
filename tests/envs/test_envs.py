"""The Gymnasium environments: Gymnasium's checker, and episodes equal to the tasks' own."""

import numpy as np
import pytest
from driving import drive

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from activetouch.actions import Move  # noqa: E402
from activetouch.envs import (  # noqa: E402
    DECIDE,
    ENV_IDS,
    ContourEnv,
    MoveSet,
    PerceptionEnv,
    PerceptionVectorEnv,
)
from activetouch.estimators import HistogramFilter  # noqa: E402
from activetouch.tasks.contour import ContourTask  # noqa: E402
from activetouch.tasks.perception import CurvatureTask, OrientationTask  # noqa: E402


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


@pytest.fixture(scope="module")
def orientation():
    return OrientationTask(c=0.01)


@pytest.fixture(scope="module")
def contour(orientation):
    return ContourTask(iterations=4, data=orientation.data)


@pytest.mark.parametrize("env_id", [i for i in ENV_IDS if i != "activetouch/Edge-v0"])
def test_registered_environments_pass_gymnasiums_checker(env_id, curvature, orientation):
    data = curvature.data if "Curvature" in env_id else orientation.data
    options = {"iterations": 3} if "Contour" in env_id else {}
    env = gym.make(env_id, render_mode="rgb_array", data=data, **options)
    check_env(env.unwrapped)
    assert env.unwrapped.render().shape == (256, 512, 3)


@pytest.mark.parametrize("name", ["curvature", "orientation"])
def test_episode_return_equals_the_tasks_for_the_active_focal_decisions(name, request):
    task = request.getfixturevalue(name)
    env = PerceptionEnv(task)
    lo, hi = task.param_bounds
    taps = []
    for theta in ([0.9, (lo[1] + hi[1]) / 2], [0.99, lo[1] + 3.0], [0.5, hi[1]]):
        policy = task.policy(theta)
        for seed in range(12):
            rewards, info = drive(env, policy, seed)
            episode = task.episode(theta, np.random.default_rng(seed))
            expected = episode.bayes_risk_return(task.c)
            assert info["taps"] == episode.taps == len(rewards)
            assert info["correct"] == episode.correct
            assert info["decision"] == episode.decision.estimate[task.what_name]
            assert info["episode_return"] == expected  # exactly: the task's own formula
            assert sum(rewards) == pytest.approx(expected, rel=1e-12)  # a float sum of terms
            taps.append(episode.taps)
    assert max(taps) > 2  # the moves were exercised, not only one-tap decisions


def test_target_actions_are_the_focal_policy(curvature):
    theta = (0.95, -12.0)
    env = PerceptionEnv(curvature, targets=[-30.0, theta[1]])
    for seed in range(8):
        env.reset(seed=seed)
        total, terminated = 0.0, False
        while not terminated:
            p = env.agent_state.probability["object"]
            _, r, terminated, _, info = env.step(DECIDE if p >= theta[0] else 2)
            total += r
        expected = curvature.episode(theta, np.random.default_rng(seed))
        assert info["taps"] == expected.taps
        assert info["episode_return"] == expected.bayes_risk_return(curvature.c)


def test_contour_return_equals_the_tasks(contour):
    threshold, offset = 0.6, 10.0
    env = ContourEnv(contour, offset=offset)
    for seed in range(6):
        env.reset(seed=seed)
        rewards, terminated = [], False
        while not terminated:
            s = env.agent_state
            if s.probability["angle"] >= threshold:
                action = DECIDE
            else:
                delta = contour.focal_point - s.estimate["position"]
                action = env.moves.action_of(Move({"position": delta}), "position")
            _, r, terminated, _, info = env.step(action)
            rewards.append(r)
        episode = contour.episode([threshold, offset], np.random.default_rng(seed))
        expected = episode.contour_return(contour.a, contour.b, contour.g)
        assert info["taps"] == episode.taps
        assert np.allclose(info["position"], episode.path[-1])
        assert info["episode_return"] == expected
        assert sum(rewards) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("targets", [None, np.linspace(-40.0, 0.0, 9)])
def test_vector_env_equals_sync_vector_env_of_single_envs(curvature, targets):
    n = 6
    batched = PerceptionVectorEnv(curvature, n, targets=targets)
    sync = gym.vector.SyncVectorEnv([lambda: PerceptionEnv(curvature, targets=targets)] * n)
    assert batched.action_space == sync.action_space
    assert batched.observation_space == sync.observation_space
    o1, _ = batched.reset(seed=11)
    o2, _ = sync.reset(seed=11)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(120):
        for key in o1:
            assert np.array_equal(o1[key], o2[key]), key
        a = rng.integers(batched.single_action_space.n, size=n)
        a[rng.random(n) < 0.25] = DECIDE
        o1, r1, t1, u1, i1 = batched.step(a)
        o2, r2, t2, u2, _ = sync.step(a)
        assert not u2.any()
        assert np.array_equal(r1, r2) and np.array_equal(t1, t2) and not u1.any()
        ends += t1.sum()
        expected = -(curvature.c * i1["taps"] + 1.0 - i1["correct"])
        assert np.allclose(i1["episode_return"][t1], expected[t1], rtol=1e-12)
    assert ends > 50


def test_make_vec_builds_the_batched_env(curvature):
    envs = gym.make_vec(ENV_IDS[0], 4, vectorization_mode="vector_entry_point", data=curvature.data)
    assert isinstance(envs.unwrapped, PerceptionVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)


def test_features_observation_is_the_tap(curvature):
    env = PerceptionEnv(curvature, observation="features")
    obs, _ = env.reset(seed=4)
    assert env.observation_space.contains(obs)
    recorded = curvature.features(curvature.data.test)
    assert np.all(recorded == obs, axis=1).any()  # one of the replayed test taps
    batched = PerceptionVectorEnv(curvature, 2, observation="features")
    first, _ = batched.reset(seed=4)
    assert np.array_equal(first[0], obs)


def test_a_users_estimator_drives_the_same_environment(curvature):
    built = []

    def my_filter(task):
        built.append(task)
        return HistogramFilter((task.where_axis, task.what_axis), task.observation_model)

    mine, default = PerceptionEnv(curvature, estimator=my_filter), PerceptionEnv(curvature)
    policy = curvature.policy([0.9, -20.0])
    for seed in range(4):
        assert drive(mine, policy, seed)[0] == drive(default, policy, seed)[0]
    assert built == [curvature] * 4
    with pytest.raises(ValueError, match="histogram filter on replayed taps"):
        PerceptionVectorEnv(mine.view, 2)


def test_bad_use_is_a_clear_error(curvature):
    with pytest.raises(ValueError, match="observation must be one of"):
        PerceptionEnv(curvature, observation="pixels")
    env = PerceptionEnv(curvature)
    with pytest.raises(RuntimeError, match="reset the environment first"):
        env.agent_state  # noqa: B018
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(env.action_space.n)
    env.step(DECIDE)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(DECIDE)
    with pytest.raises(ValueError, match="not a whole number of cells"):
        env.action_of(Move({"position": 0.1}))
    with pytest.raises(ValueError, match="beyond reach"):
        MoveSet(0.4, 3).action_of(Move({"position": 2.0}), "position")
    with pytest.raises(ValueError, match="need 3 seeds"):
        PerceptionVectorEnv(curvature, 3).reset(seed=[1, 2])


def test_forced_decision_after_max_steps(curvature):
    task = CurvatureTask(c=0.1, data=curvature.data, max_steps=3)
    env = PerceptionEnv(task)
    env.reset(seed=1)
    still = env.moves.action_of(Move({"position": 0.0}), "position")
    results = [env.step(still) for _ in range(3)]
    assert [r[2] for r in results] == [False, False, True]
    assert results[-1][4]["forced"] and results[-1][4]["taps"] == 3
