"""Policy families on the focal perception tasks: the fast path only where it is declared,
and then with the generic loop's numbers."""

import numpy as np
import pytest

from activetouch.estimators import ObservationModel, check_training_set
from activetouch.policies import (
    ActiveFocalFamily,
    PassiveRandomFamily,
    PassiveStationary,
    PassiveStationaryFamily,
    PolicyFamily,
)
from activetouch.tasks.perception import CurvatureTask
from activetouch.tasks.task import Task


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


def generators(n, samples, seed):
    return [[np.random.default_rng([seed, i, s]) for s in range(samples)] for i in range(n)]


def test_fast_path_equals_the_generic_loop_exactly(curvature):
    """ActiveFocalFamily declares the fast path: with one generator per episode the engine
    makes the generic loop's draws, so every return is the same number."""
    assert curvature.vectorised and curvature.family.fast_path
    rng = np.random.default_rng(0)
    thetas = np.c_[rng.uniform(0.2, 0.99, 60), rng.uniform(-40, 0, 60)]
    fast = curvature.batch(thetas, generators(60, 2, 1))
    loop = Task.batch(curvature, thetas, generators(60, 2, 1))
    np.testing.assert_array_equal(fast, loop)


class Stationary(CurvatureTask):
    """The issue's case: a subclass whose policy never moves."""

    def policy(self, theta):
        t = self.check_thetas(theta)[0]
        return PassiveStationary(t[0], "position", "object", self.max_steps)


def mean_and_error(x):
    x = np.asarray(x, dtype=float)
    return x.mean(), x.std(ddof=1) / np.sqrt(x.size)


@pytest.mark.parametrize("how", ["family", "subclass"])
def test_a_non_focal_policy_is_what_the_objective_runs(curvature, how):
    """episode() and objective() give the same mean return for a policy that is not
    ActiveFocal, and it is not ActiveFocal's return."""
    if how == "family":
        task = CurvatureTask(c=0.1, policy=PassiveStationaryFamily((0.01, 0.999)))
        theta = np.array([0.95])
    else:
        task = Stationary(c=0.1)
        theta = np.array([0.95, -20.0])
    assert not task.vectorised
    n = 150
    episodes = [
        task.episode_return(task.episode(theta, np.random.default_rng([7, i]))) for i in range(n)
    ]
    objective = [task.objective(theta, np.random.default_rng([8, i])) for i in range(n)]
    m1, e1 = mean_and_error(episodes)
    m2, e2 = mean_and_error(objective)
    assert abs(m1 - m2) < 4 * np.hypot(e1, e2)
    focal = curvature.batch([[0.95, -20.0]], generators(1, n, 9))[0]
    m3, e3 = mean_and_error(focal)
    # staying put at a random start taps the same place until the cap: far costlier
    assert m2 < m3 - 4 * np.hypot(e2, e3)


def test_passive_random_family(curvature):
    task = CurvatureTask(c=0.1, policy=PassiveRandomFamily((0.01, 0.999)))
    assert task.param_names == ("threshold",) and task.param_units == ("probability",)
    assert not task.vectorised
    policy = task.policy([0.9])
    assert (policy.low, policy.high) == (-40.0, 0.0)
    assert task.batch([[0.9]], generators(1, 3, 0)).shape == (1, 3)
    with pytest.raises(ValueError, match="no vectorised engine"):
        task.run_batch([[0.9]], np.random.default_rng(0))


def test_the_fast_path_needs_whole_cell_moves():
    task = CurvatureTask(c=0.1, quantise_moves=False)
    assert not task.vectorised


class Undeclared(ActiveFocalFamily):
    """ActiveFocal's policies without the declaration: the generic loop runs them."""

    fast_path = None


def test_an_undeclared_family_runs_the_generic_loop(curvature):
    task = CurvatureTask(c=0.1, policy=Undeclared((0.01, 0.999), (-40.0, 0.0)))
    assert not task.vectorised
    thetas = np.array([[0.9, -20.0], [0.5, -5.0]])
    np.testing.assert_array_equal(
        task.batch(thetas, generators(2, 3, 4)), curvature.batch(thetas, generators(2, 3, 4))
    )


def test_policy_family_contract():
    with pytest.raises(TypeError, match="PolicyFamily"):
        CurvatureTask(c=0.1, policy=object())
    with pytest.raises(ValueError, match="threshold bounds"):
        ActiveFocalFamily((0.0, 1.0), (-40.0, 0.0))
    with pytest.raises(TypeError):
        PolicyFamily()


class Centroid(ObservationModel):
    """A discrete model of one's own: Gaussian around each state's mean feature."""

    scale = 1.0

    def fit(self, taps, state_index, n_states=None):
        x, idx, n = check_training_set(taps, state_index, n_states)
        self.n_states = n
        self.mean = np.stack([x[idx == s].mean(axis=0) for s in range(n)])
        self.variance = float(np.mean((x - self.mean[idx]) ** 2))
        return self

    def log_likelihood(self, observation, states=None):
        d = np.asarray(observation, dtype=float) - self.mean
        ll = -0.5 * self.scale * np.mean(d**2, axis=1) / self.variance
        return ll if states is None else ll[np.asarray(states, dtype=np.intp)]


def test_a_custom_observation_model_runs_on_the_fast_path(curvature):
    task = CurvatureTask(c=0.1, likelihood=Centroid())
    assert task.vectorised
    assert task.table.shape == curvature.table.shape
    rng = np.random.default_rng(3)
    thetas = np.c_[rng.uniform(0.5, 0.99, 40), rng.uniform(-40, 0, 40)]
    np.testing.assert_array_equal(
        task.batch(thetas, generators(40, 2, 5)), Task.batch(task, thetas, generators(40, 2, 5))
    )
    assert "Centroid" in repr(task)
