import numpy as np
import pytest

from activetouch.estimators import HistogramFilter
from activetouch.tasks.focal_batch import EpisodeDraws
from activetouch.tasks.perception import CurvatureTask, OrientationTask
from activetouch.tasks.replay import ReplayWorld


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


def test_structure(curvature):
    assert curvature.grid_shape == (100, 5)
    assert curvature.where_axis.spacing == pytest.approx(0.4)
    assert curvature.table.shape == (2000, 500)
    lo, hi = curvature.param_bounds
    assert lo.tolist() == [0.01, -40.0] and hi.tolist() == [0.999, 0.0]
    assert isinstance(curvature.estimator(), HistogramFilter)


class ScriptedStarts(ReplayWorld):
    """A replay world whose resets follow a list of (class index, position) starts."""

    def __init__(self, base, starts):
        self.__dict__.update(base.__dict__)
        self.starts = list(starts)

    def reset(self, rng):
        self._rng = rng
        self._k, self._x = self.starts.pop(0)
        return self._tap()


def test_vectorised_episodes_equal_the_generic_loop(curvature):
    """FocalEngine is run_episode(HistogramFilter, ActiveFocal, ReplayWorld), vectorised."""
    rng = np.random.default_rng(0)
    n = 300
    k = rng.integers(5, size=n)
    x = curvature.world.positions[rng.integers(400, size=n)]
    thetas = np.c_[rng.uniform(0.2, 0.99, n), rng.uniform(-40, 0, n)]
    draws = EpisodeDraws(k, x, np.random.default_rng(1).random((n, curvature.max_steps)))
    batch = curvature.run_batch(thetas, draws=draws)
    scripted = ScriptedStarts(curvature.world, zip(k, x, strict=True))
    from activetouch.tasks.episode import run_episode

    for i in range(n):
        ep = run_episode(
            scripted,
            curvature.estimator(),
            curvature.policy(thetas[i]),
            np.random.default_rng(2),
            curvature.max_steps,
            "object",
        )
        assert ep.taps == batch.taps[i], i
        assert ep.decision.estimate["object"] == batch.decision[i], i


def test_realistic_difficulty(curvature):
    rng = np.random.default_rng(1)
    # single taps at random positions (a threshold every posterior reaches): clearly imperfect
    single = curvature.run_batch(np.tile([0.01, -20.0], (20000, 1)), rng)
    assert np.all(single.taps == 1)
    assert 0.35 < single.correct.mean() < 0.85
    # starting near the axis with the focal point on it, more taps raise accuracy
    near = curvature.world.positions[np.abs(curvature.world.positions + 20) <= 6]
    classes, starts = rng.integers(5, size=5000), rng.choice(near, 5000)
    accuracy = []
    for taps in (1, 3):
        curvature.max_steps = taps
        draws = EpisodeDraws(classes, starts, rng.random((5000, taps)))
        b = curvature.run_batch(np.tile([0.999, -20.0], (5000, 1)), draws=draws)
        accuracy.append(b.correct.mean())
    curvature.max_steps = 50
    assert accuracy[1] > accuracy[0] + 0.02
    assert 1 - accuracy[1] < 0.5 * (1 - accuracy[0])  # at least half the errors go


def test_objective_surface_peaks_inside_the_threshold_range(curvature):
    thresholds = np.array([0.02, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 0.99])
    s = curvature.surface(
        thresholds, np.array([-30.0, -20.0, -10.0]), 1500, np.random.default_rng(2)
    )
    i = int(np.argmax(s.mean.max(axis=1)))
    assert 0 < i < len(thresholds) - 1, s.mean
    _, f, best = s.argmax()
    assert -0.5 < best < -0.1 and f == -20.0
    assert s.mean.shape == s.std.shape == (8, 3) and s.samples == 1500


def test_objective_api(curvature):
    r1 = curvature.objective([0.5, -20.0], np.random.default_rng(5))
    r2 = curvature.objective([0.5, -20.0], np.random.default_rng(5))
    assert r1 == r2 and r1 <= -0.1
    gens = [[np.random.default_rng(i * 10 + s) for s in range(3)] for i in range(2)]
    out = curvature.batch(np.array([[0.5, -20.0], [0.9, -10.0]]), gens)
    assert out.shape == (2, 3)
    # each episode depends on its own generator only, however the batch is grouped
    assert out[0, 1] == curvature.objective([0.5, -20.0], np.random.default_rng(1))
    assert out[1, 2] == curvature.objective([0.9, -10.0], np.random.default_rng(12))
    curvature.workers = 2
    again = curvature.batch(
        np.array([[0.5, -20.0], [0.9, -10.0]]),
        [[np.random.default_rng(i * 10 + s) for s in range(3)] for i in range(2)],
    )
    curvature.workers = 1
    np.testing.assert_array_equal(out, again)
    ep = curvature.episode([0.5, -20.0], np.random.default_rng(0))
    assert ep.taps >= 1 and ep.what == "object"


@pytest.mark.parametrize(
    "theta, match",
    [
        ([0.5, 5.0], "outside the bounds"),
        ([0.0, -20.0], "outside the bounds"),
        ([0.5], "threshold, focal point"),
        ([np.nan, -20.0], "finite"),
    ],
)
def test_bad_theta(curvature, theta, match):
    with pytest.raises(ValueError, match=match):
        curvature.policy(theta)


def test_cell_replay_lets_repeated_taps_see_new_recordings(curvature):
    nearest = CurvatureTask(c=0.001, data=curvature.data)
    cell = CurvatureTask(c=0.001, data=curvature.data, replay="cell")
    theta = np.tile([0.9, -21.5], (5000, 1))
    stuck = {}
    for name, task in (("nearest", nearest), ("cell", cell)):
        stuck[name] = np.mean(task.run_batch(theta, np.random.default_rng(3)).taps == 50)
    # over 20,000 episodes, 8.4% and 3.1% reach 50 taps without deciding
    assert stuck["nearest"] > 0.065 and stuck["cell"] < 0.045
    assert "replay='cell'" in repr(cell) and "replay" not in repr(nearest)
    with pytest.raises(ValueError, match="replay must be"):
        CurvatureTask(data=curvature.data, replay="random")


def test_bad_configuration(curvature):
    with pytest.raises(ValueError, match="positive"):
        CurvatureTask(c=0.0, data=curvature.data)
    with pytest.raises(ValueError, match="threshold bounds"):
        CurvatureTask(data=curvature.data, threshold_bounds=(0.0, 1.0))
    with pytest.raises(ValueError, match="validation"):
        CurvatureTask(data=curvature.data, likelihood_scale="fit")


def test_orientation_task_and_fitted_scale():
    task = OrientationTask(c=0.1, likelihood_scale="fit")
    assert task.grid_shape == (40, 36)
    assert task.likelihood.scale > 1.0  # the BRL mean likelihood is too flat on single taps
    b = task.run_batch(np.tile([0.9, 10.0], (2000, 1)), np.random.default_rng(0))
    assert b.correct.mean() > 0.8
