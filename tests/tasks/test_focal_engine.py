"""The streamed focal engine against the previous (reference) one: the same episodes, bitwise."""

import numpy as np
import pytest

from activetouch.tasks.focal_batch import EpisodeDraws
from activetouch.tasks.perception import CurvatureTask


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


FIELDS = ("taps", "correct", "decision", "truth", "start")


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("max_steps", [50, 3])
def test_streamed_engine_equals_the_reference_bit_for_bit(curvature, seed, max_steps):
    rng = np.random.default_rng(seed)
    lo, hi = curvature.param_bounds
    n = 3000
    # policies over the whole box, and one fixed policy (a single shared threshold)
    thetas = np.concatenate([lo + (hi - lo) * rng.random((n, 2)), np.tile([0.35, -20.0], (n, 1))])
    thr, foc = curvature.family.engine_parameters(thetas)
    draws = EpisodeDraws.sample(curvature.engine.world, 2 * n, max_steps, rng)
    new = curvature.engine.run(thr, foc, max_steps=max_steps, draws=draws)
    ref = curvature.engine.run(thr, foc, max_steps=max_steps, draws=draws, reference=True)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(new, f), getattr(ref, f))
    assert (new.taps == max_steps).any() and (new.taps < max_steps).any()


def test_results_do_not_depend_on_threads(curvature):
    thr, foc = np.full(2000, 0.9), np.linspace(-40.0, 0.0, 2000)
    draws = EpisodeDraws.sample(curvature.engine.world, 2000, 50, np.random.default_rng(5))
    one = curvature.engine.run(thr, foc, draws=draws)
    two = curvature.engine.run(thr, foc, draws=draws, workers=2)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(one, f), getattr(two, f))


def test_surface_in_one_call_equals_chunked_reference_episodes(curvature):
    thresholds, focal = np.array([0.3, 0.95]), np.array([-30.0, -20.0, -5.0])
    samples = 40
    surface = curvature.surface(thresholds, focal, samples, np.random.default_rng(7), chunk=70)
    grid = np.stack(np.meshgrid(thresholds, focal, indexing="ij"), axis=-1).reshape(-1, 2)
    thetas = np.repeat(grid, samples, axis=0)
    rng = np.random.default_rng(7)
    returns = []
    for i in range(0, len(thetas), 70):
        thr, foc = curvature.family.engine_parameters(thetas[i : i + 70])
        batch = curvature.engine.run(thr, foc, rng, curvature.max_steps, reference=True)
        returns.append(batch.returns(curvature.c))
    r = np.concatenate(returns).reshape(len(thresholds), len(focal), samples)
    np.testing.assert_array_equal(surface.mean, r.mean(axis=2))
    np.testing.assert_array_equal(surface.std, r.std(axis=2))


@pytest.mark.parametrize("bad", [1.5, 0.0, np.nan])
def test_a_bad_threshold_is_named(curvature, bad):
    with pytest.raises(ValueError, match="decision threshold must be in"):
        curvature.engine.run([0.5, bad], [0.0, 0.0], np.random.default_rng(0))
