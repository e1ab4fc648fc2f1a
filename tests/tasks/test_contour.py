import numpy as np
import pytest

from activetouch.policies.contour import ContourFollower
from activetouch.tasks import contour_batch
from activetouch.tasks.contour import ContourTask, ContourWorld
from activetouch.tasks.contour_batch import ContourDraws
from activetouch.tasks.replay import ReplayWorld
from activetouch.tasks.task import Task


@pytest.fixture(scope="module")
def contour():
    return ContourTask(iterations=20)


@pytest.fixture(scope="module")
def short(contour):
    return ContourTask(iterations=4, data=contour.orientation.data)


def test_world_maps_cartesian_positions_to_edge_states():
    replay = ReplayWorld(
        [0.0, 10.0, 20.0] * 2, [0.0] * 3 + [90.0] * 3, np.eye(6), what_name="angle"
    )
    w = ContourWorld(replay, radius=54.0)
    angle, r = w.state_of([[54.0, 0.0], [0.0, 60.0], [-50.0, 0.0]])
    np.testing.assert_allclose(angle, [90.0, 180.0, 270.0])
    np.testing.assert_allclose(r, [10.0, 16.0, 6.0])
    w.reset(np.random.default_rng(0))
    assert abs(w.true_state["position"] - 10.0) <= 1.0
    with pytest.raises(ValueError, match="angle"):
        ContourWorld(ReplayWorld([0.0], [0.0], np.eye(1)))


def test_following_the_edge(contour):
    rng = np.random.default_rng(0)
    ep = contour.episode([0.5, 0.0], rng)
    assert ep.path.shape == (ep.taps, 2)
    assert ep.taps >= 21 and ep.estimates.shape == (21, 2)
    # the sensor stays on the edge: within a couple of mm all the way round
    assert np.abs(ep.true_errors).max() < 3.0
    radius = np.hypot(ep.path[:, 0], ep.path[:, 1])
    assert np.all(np.abs(radius - 54.0) < 5.0)
    # it travels about one prediction step per iteration
    travelled = np.linalg.norm(np.diff(ep.path[ep.kind == "predict"], axis=0), axis=1)
    assert np.median(travelled) == pytest.approx(5.0, abs=1.0)
    r = ep.contour_return(0.001, 0.001, 0.001)
    assert r == pytest.approx(-0.001 * (ep.taps + ep.active_length + ep.tracking_error))


def test_offset_matters(contour):
    rng = np.random.default_rng(1)
    straight = np.mean([contour.objective([0.5, 0.0], rng) for _ in range(5)])
    skewed = np.mean([contour.objective([0.5, 40.0], rng) for _ in range(5)])
    assert straight > skewed


def test_bad_theta(contour):
    with pytest.raises(ValueError, match="outside the bounds"):
        contour.episode([0.5, 90.0], np.random.default_rng(0))
    with pytest.raises(ValueError, match="threshold, offset"):
        contour.episode([0.5], np.random.default_rng(0))
    with pytest.raises(ValueError, match="non-negative"):
        ContourTask(a=-1.0, data=contour.orientation.data)


def generators(n, samples, seed):
    return [[np.random.default_rng([seed, i, s]) for s in range(samples)] for i in range(n)]


def test_the_engine_gives_the_generic_loops_returns_exactly(short):
    """ContourFamily declares the contour follower as its fast path: with one generator per
    episode the engine draws what run_episode draws, so every return is the same number."""
    task = short
    assert task.vectorised and task.family.fast_path is ContourFollower
    rng = np.random.default_rng(0)
    thetas = np.c_[rng.uniform(0.05, 0.95, 30), rng.uniform(-45, 45, 30)]
    fast = task.batch(thetas, generators(30, 2, 1))
    loop = Task.batch(task, thetas, generators(30, 2, 1))
    np.testing.assert_array_equal(fast, loop)
    # the screened fast arithmetic and the exact (log-space) one agree on the same draws
    gens = [g for row in generators(30, 2, 1) for g in row]
    draws = ContourDraws.per_episode(gens, task.engine_policy.max_taps)
    t = np.repeat(thetas, 2, axis=0)
    exact = task.engine.run(t[:, 0], t[:, 1], task.engine_policy, draws=draws, exact=True)
    np.testing.assert_array_equal(exact.returns(task.a, task.b, task.g), fast.ravel())


def test_unsure_episodes_are_rerun_exactly(short, monkeypatch):
    """Episodes whose fast marginals come near a threshold or a tie take the exact arithmetic:
    with a slack that doubts every decision, all are rerun and the numbers do not change."""
    task = short
    rng = np.random.default_rng(2)
    thetas = np.c_[rng.uniform(0.05, 0.95, 12), rng.uniform(-45, 45, 12)]
    loop = Task.batch(task, thetas, generators(12, 1, 3))
    monkeypatch.setattr(contour_batch, "SLACK", 2.0)
    gens = [g for row in generators(12, 1, 3) for g in row]
    draws = ContourDraws.per_episode(gens, task.engine_policy.max_taps)
    batch = task.engine.run(thetas[:, 0], thetas[:, 1], task.engine_policy, draws=draws)
    assert batch.rerun.all()
    np.testing.assert_array_equal(batch.returns(task.a, task.b, task.g), loop.ravel())


FIELDS = ("taps", "active_length", "tracking_error", "rerun")


@pytest.mark.parametrize("slack", [contour_batch.SLACK, 1e-3])
def test_the_compiled_kernel_gives_the_numpy_paths_episodes(short, monkeypatch, slack):
    """The fused kernel's marginals screen as numpy's do: the same returns and, with a slack
    that doubts a good share of the decisions, the same episodes rerun exactly."""
    monkeypatch.setattr(contour_batch, "SLACK", slack)
    rng = np.random.default_rng(8)
    lo, hi = short.param_bounds
    thetas = np.r_[lo + (hi - lo) * rng.random((150, 2)), np.tile([0.5, 0.0], (50, 1))]
    draws = ContourDraws.sample(200, short.engine_policy.max_taps, rng)
    thr, off = thetas[:, 0], thetas[:, 1]
    new = short.engine.run(thr, off, short.engine_policy, draws=draws)
    ref = short.engine.run(thr, off, short.engine_policy, draws=draws, reference=True)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(new, f), getattr(ref, f))
    if slack > contour_batch.SLACK:
        assert 0 < new.rerun.sum() < 200


def test_the_kernels_update_and_marginals(short):
    """The product is numpy's bit for bit; the marginals are the normalised sums to 1e-14."""
    from activetouch.beliefs.kernels import pairwise_plan
    from activetouch.tasks.kernels.contour import update_contour_beliefs

    table = short.engine.probabilities
    m, (n_where, n_what) = 40, table.shape[1:]
    rng = np.random.default_rng(1)
    p = rng.random((m, n_where, n_what)) ** 20 * np.where(rng.random((m, 1, 1)) < 0.3, 1e-25, 1.0)
    taps = rng.integers(0, table.shape[0], m)
    offset = rng.integers(0, n_where, m)
    rows = (np.arange(n_where) - offset[:, None]) % n_where  # stored row f holds cell rows[f]
    expected = p * table[taps[:, None], rows]
    where, what = np.empty((m, n_where)), np.empty((m, n_what))
    total, ties = np.empty(m), np.empty((2, m), dtype=bool)
    got = p.copy()
    update_contour_beliefs(
        got, table, taps, offset, pairwise_plan(n_where), where, what, total, *ties, 1e-9
    )
    exact_total = expected.sum(axis=(1, 2))
    small = exact_total < 1e-20
    assert small.any() and not small.all()
    np.testing.assert_array_equal(got[~small], expected[~small])
    np.testing.assert_allclose(got[small], expected[small] / exact_total[small, None, None])
    np.testing.assert_allclose(total, np.where(small, 1.0, exact_total), rtol=1e-14)
    cells = expected.sum(axis=2)[np.arange(m)[:, None], np.argsort(rows, axis=1)]
    np.testing.assert_allclose(where, cells / exact_total[:, None], rtol=1e-13)
    np.testing.assert_allclose(what, expected.sum(axis=1) / exact_total[:, None], rtol=1e-13)
    np.testing.assert_array_equal(ties[0], contour_batch._near_tie(where))
    np.testing.assert_array_equal(ties[1], contour_batch._near_tie(what))


def test_sharp_likelihoods_take_the_exact_arithmetic(contour):
    """A likelihood 300 times sharper could drive the fast path's probabilities out of a
    double's range within a correction sequence: every episode then runs in log space."""
    sharp = ContourTask(iterations=2, data=contour.orientation.data, likelihood_scale=300.0)
    assert sharp.engine.span * sharp.max_corrections > 600
    thetas = np.array([[0.5, 0.0], [0.9, 20.0], [0.2, -30.0]])
    fast = sharp.batch(thetas, generators(3, 2, 4))
    np.testing.assert_array_equal(fast, Task.batch(sharp, thetas, generators(3, 2, 4)))


def test_one_generator_gives_the_loops_returns_in_distribution(short):
    """returns(thetas, rng) draws every episode from one generator in the engine's order, not
    the loop's: the same returns in distribution (means within 4 standard errors, 1,500
    episodes each, against the per-episode draws that equal the loop's exactly)."""
    theta = np.tile([0.6, 5.0], (1500, 1))
    one = short.returns(theta, np.random.default_rng(5))
    per = short.batch(theta[:1], generators(1, 1500, 6))[0]
    se = np.hypot(one.std(ddof=1), per.std(ddof=1)) / np.sqrt(1500)
    assert abs(one.mean() - per.mean()) < 4 * se
    assert one.std() > 0


class OwnPolicy(ContourTask):
    def policy(self, theta):
        return super().policy(theta)


def test_overridden_parts_run_the_generic_loop(short):
    own = OwnPolicy.__new__(OwnPolicy)
    own.__dict__.update(short.__dict__)
    assert not own.vectorised
    with pytest.raises(ValueError, match="no vectorised engine"):
        own.run_batch([[0.5, 0.0]])
    loop = own.batch([[0.5, 0.0]], generators(1, 2, 9))
    np.testing.assert_array_equal(loop, short.batch([[0.5, 0.0]], generators(1, 2, 9)))


def test_numpys_float_remainder_and_angle_factors_in_the_compiled_loop():
    """The compiled loop's ``%``, degrees and radians are NumPy's, bit for bit."""
    from activetouch.tasks.kernels import contour as kernel

    rng = np.random.default_rng(3)
    a = np.r_[
        rng.uniform(-1e3, 1e3, 2000),
        rng.uniform(-1e-12, 1e-12, 100),
        [0.0, -0.0, 360.0, -360.0, 720.0, 180.0, -180.0, 359.99999999999994, -1e-300, 1e300],
    ]
    for b in (360.0, -360.0, 1.5):
        got = np.array([kernel.np_mod(x, b) for x in a])
        np.testing.assert_array_equal(got, np.mod(a, b))
        assert np.array_equal(np.signbit(got), np.signbit(np.mod(a, b)))
    np.testing.assert_array_equal(a * kernel._DEGREES, np.degrees(a))
    np.testing.assert_array_equal(a * kernel._RADIANS, np.radians(a))


@pytest.mark.parametrize("neighbours", [True, False])
def test_the_compiled_loop_gives_the_python_loops_episodes(short, monkeypatch, neighbours):
    """The whole step compiled (NumPy's trigonometry aside) gives the episodes of the Python
    loop over the same fused update, through slot refills, drops and exact reruns (a slack of
    1e-3 doubts a share of the decisions), with either nearest-class search."""
    import copy

    monkeypatch.setattr(contour_batch, "SLACK", 1e-3)
    engine = copy.copy(short.engine)
    engine.slots = 8
    if not neighbours:
        engine.world = copy.copy(engine.world)
        engine.world._neighbours_suffice = False
    assert engine._compiled_world() is not None
    rng = np.random.default_rng(11)
    lo, hi = short.param_bounds
    thetas = lo + (hi - lo) * rng.random((40, 2))
    draws = ContourDraws.sample(40, short.engine_policy.max_taps, rng)
    thr, off, policy = thetas[:, 0], thetas[:, 1], short.engine_policy
    new = engine.run(thr, off, policy, draws=draws)
    beliefs = contour_batch._CompiledBeliefs(engine.probabilities, 8)
    old = engine._episodes(beliefs, thr, off, policy, draws.uniforms)
    for f, got, want in zip(
        FIELDS,
        engine._compiled_episodes(engine._compiled_world(), thr, off, policy, draws.uniforms),
        old,
        strict=True,
    ):
        np.testing.assert_array_equal(got, want, err_msg=f)
    assert 0 < new.rerun.sum() < 40
    np.testing.assert_array_equal(new.rerun, old[3])


def test_a_world_with_its_own_lookup_takes_the_python_loop(short):
    class OwnWorld(ContourWorld):
        def state_of(self, xy):
            return super().state_of(xy)

    import copy

    engine = copy.copy(short.engine)
    engine.world = OwnWorld(short.engine.world.replay, short.engine.world.radius)
    assert engine._compiled_world() is None
    batch = engine.run([0.5, 0.9], [0.0, 10.0], short.engine_policy, rng=np.random.default_rng(0))
    ref = short.engine.run(
        [0.5, 0.9], [0.0, 10.0], short.engine_policy, rng=np.random.default_rng(0)
    )
    np.testing.assert_array_equal(batch.taps, ref.taps)
