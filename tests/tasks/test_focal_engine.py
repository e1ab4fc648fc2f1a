"""The compiled focal engine against its numpy reference path: the same episodes, bitwise."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from activetouch.beliefs import GridAxis
from activetouch.tasks.focal_batch import EpisodeDraws, FocalEngine
from activetouch.tasks.perception import CurvatureTask
from activetouch.tasks.replay import ReplayWorld


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


FIELDS = ("taps", "correct", "decision", "truth", "start")


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("max_steps", [50, 3])
def test_compiled_engine_equals_the_numpy_reference_bit_for_bit(curvature, seed, max_steps):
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


def same_records(new, ref):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(new, f), getattr(ref, f))
    np.testing.assert_array_equal(new.probability, ref.probability)
    np.testing.assert_array_equal(new.estimate, ref.estimate)


def test_thresholds_on_the_marginals_decide_alike(curvature):
    """Thresholds exactly at (and one ulp either side of) a marginal the episode reaches."""
    rng = np.random.default_rng(11)
    n, engine = 600, curvature.engine
    foc = rng.uniform(-40.0, 0.0, n)
    draws = EpisodeDraws.sample(engine.world, n, 50, rng)
    seen = engine.run(0.999, foc, draws=draws, record=True, reference=True)
    steps = rng.integers(0, np.maximum(seen.taps, 1))
    p = seen.probability[np.arange(n), steps]
    for thr in (p, np.nextafter(p, 0.0), np.minimum(np.nextafter(p, 2.0), 1.0)):
        new = engine.run(thr, foc, draws=draws, record=True)
        ref = engine.run(thr, foc, draws=draws, record=True, reference=True)
        same_records(new, ref)
    # the thresholds at the marginals stop some episodes exactly there
    assert (engine.run(p, foc, draws=draws).taps == steps + 1).mean() > 0.5


@pytest.fixture(scope="module")
def ties():
    """A small world whose likelihoods take three values: marginals tie all the time."""
    where, what = np.repeat(np.arange(8.0), 6), np.tile(np.repeat([0.0, 1.0, 2.0], 2), 8)
    world = ReplayWorld(where, what, np.zeros((where.size, 1)))
    levels = np.log([1.0, 0.5, 0.25])
    table = levels[np.random.default_rng(3).integers(0, 3, (where.size, 24))]
    table[:, 1::3] = table[:, ::3]  # two "what" classes alike in every cell
    table[::2] = 0.0  # flat rows: every marginal ties
    grid = GridAxis("position", np.arange(8.0)), GridAxis("object", [0.0, 1.0, 2.0])
    return FocalEngine(world, table, *grid)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ties_break_alike(ties, seed):
    rng = np.random.default_rng(seed)
    n = 400
    thr = rng.choice([0.5, 0.6, 2 / 3, 0.75, 1.0], n)
    foc = rng.choice([-3.0, 0.0, 2.5, 3.5, 7.0, 20.0], n) + rng.choice([0.0, 0.5], n)
    draws = EpisodeDraws.sample(ties.world, n, 12, rng)
    new = ties.run(thr, foc, max_steps=12, draws=draws, record=True)
    ref = ties.run(thr, foc, max_steps=12, draws=draws, record=True, reference=True)
    same_records(new, ref)
    plain = ties.run(thr, foc, max_steps=12, draws=draws)
    np.testing.assert_array_equal(plain.taps, ref.taps)


@settings(max_examples=40, deadline=None)
@given(
    m=st.integers(1, 4),
    n_where=st.integers(1, 300),
    n_what=st.integers(1, 11),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_kernels_sum_is_numpys(m, n_where, n_what, seed):
    """The normalising sum the kernel computes is ``sum(axis=(1, 2))``'s, bit for bit."""
    from activetouch.beliefs.kernels import pairwise_plan
    from activetouch.tasks.kernels.focal import _product_sum

    rng = np.random.default_rng(seed)
    belief = rng.random((m, n_where, n_what)) ** rng.uniform(1.0, 30.0)
    row = rng.random((m, n_where * n_what))
    expected = (belief * row.reshape(belief.shape)).sum(axis=(1, 2))
    plan = pairwise_plan(n_where * n_what)
    stack = np.empty(plan.shape[0])
    flat = belief.reshape(m, -1).copy()
    got = [_product_sum(flat[i], row[i], plan, stack) for i in range(m)]
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(flat, (belief * row.reshape(belief.shape)).reshape(m, -1))
