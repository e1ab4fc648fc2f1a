"""Counterfactual threshold outcomes: recorded episodes replayed at lower thresholds."""

import json

import numpy as np
import pytest

from activetouch.policies import ActiveFocal
from activetouch.policies.family import ActiveFocalFamily, PolicyContext, PolicyFamily
from activetouch.search import Bounds, make_optimiser, optimise
from activetouch.tasks.focal_batch import EpisodeDraws
from activetouch.tasks.perception import CurvatureTask
from activetouch.tasks.threshold_curves import (
    ThresholdCurves,
    check_threshold_independent,
    episode_curves,
)

THRESHOLDS = [0.05, 0.3, 0.374, 0.5, 0.6, 0.8, 0.95]


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


def test_recording_changes_no_episode_and_replay_reproduces_lower_thresholds(curvature):
    n = 1500
    rng = np.random.default_rng(3)
    foc = rng.uniform(-40.0, 0.0, n)
    draws = EpisodeDraws.sample(curvature.engine.world, n, 50, rng)
    plain = curvature.engine.run(0.999, foc, draws=draws)
    batch = curvature.engine.run(0.999, foc, draws=draws, record=True)
    for f in ("taps", "correct", "decision"):
        np.testing.assert_array_equal(getattr(plain, f), getattr(batch, f))
    assert batch.probability.shape == (n, 50)
    curves = ThresholdCurves.from_batch(batch, 0.999, 50)
    taps, correct, seen = curves.outcomes(THRESHOLDS)
    assert seen.all()
    for j, t in enumerate(THRESHOLDS):
        run = curvature.engine.run(t, foc, draws=draws)
        np.testing.assert_array_equal(taps[:, j], run.taps)
        np.testing.assert_array_equal(correct[:, j], run.correct)
    # both ends are exercised: one-tap decisions and forced ones
    assert taps[:, 0].max() == 1 and (taps[:, -1] == 50).sum() > 100
    # censored: run to 0.6, every threshold up to it is known, exactly as above
    low = ThresholdCurves.from_batch(
        curvature.engine.run(0.6, foc, draws=draws, record=True), 0.6, 50
    )
    t6, c6, s6 = low.outcomes(THRESHOLDS)
    assert s6[:, :5].all() and not s6[:, 5].all()
    np.testing.assert_array_equal(t6[:, :5], taps[:, :5])
    np.testing.assert_array_equal(c6[:, :5], correct[:, :5])
    np.testing.assert_array_equal(t6[s6], taps[s6])  # known beyond the cap = the true outcome
    saved = ThresholdCurves.from_json(json.loads(json.dumps(low.to_json())))
    for a, b in zip(saved.outcomes(THRESHOLDS), low.outcomes(THRESHOLDS), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_generic_loop_gives_the_same_curves(curvature):
    episodes = [
        curvature.episode([0.9, f], np.random.default_rng(i))
        for i, f in enumerate(np.linspace(-30.0, -10.0, 12))
    ]
    curves = ThresholdCurves.from_episodes(episodes, 0.9, curvature.max_steps)
    taps, correct, seen = curves.outcomes([0.374, 0.6])
    assert seen.all()
    for j, t in enumerate([0.374, 0.6]):
        for i, f in enumerate(np.linspace(-30.0, -10.0, 12)):
            lower = curvature.episode([t, f], np.random.default_rng(i))
            assert (taps[i, j], correct[i, j]) == (lower.taps, lower.correct)


class Cautious(ActiveFocal):
    """Moves by half as far once the belief nears its threshold: moves depend on it."""

    def move(self, state):
        step = super().move(state)
        return step / 2 if state.probability[self.what] > self.threshold / 2 else step


class CautiousFamily(ActiveFocalFamily):
    threshold_index = None
    fast_path = False

    def policy(self, theta, context: PolicyContext) -> Cautious:
        t = np.asarray(theta, dtype=float)
        return Cautious(t[0], t[1], context.where, context.what, context.max_steps)


def test_a_family_whose_moves_depend_on_the_threshold_is_refused():
    family = CautiousFamily((0.01, 0.999), (-40.0, 0.0))
    assert isinstance(family, PolicyFamily)
    with pytest.raises(ValueError, match="CautiousFamily declares no threshold_index"):
        check_threshold_independent(family)
    task = CurvatureTask(c=0.1, policy=family)
    with pytest.raises(ValueError, match="counterfactual threshold outcomes would be wrong"):
        episode_curves(task, [[0.5, -20.0]], [np.random.default_rng(0)])


# results.md 4.1.7
FIRST_BUILT = {"noise": "fitted", "design": "ucb", "pool_first_tap": False, "step_guard": 0.0}


def test_curve_bo_recommends_for_every_c_from_one_small_run(curvature):
    bounds = Bounds(*curvature.param_bounds)
    opt = make_optimiser("curve-bo", bounds, rng=0, n_init=6, candidates=41, **FIRST_BUILT)
    result = optimise(curvature, opt, trials=24, seed=5)
    # every episode ran to the cap, 0.6, and each trial's return is its episode's
    assert np.all(result.thetas[:, 0] == 0.6) and result.returns.shape == (24, 1)
    assert opt.curves.n == 24 and int(opt.curves.taps.sum()) == 177
    recs = {c: opt.recommend(c=c) for c in (1.0, 0.1, 0.001)}
    # 24 episodes place one tap's return well: a tap costs as much as an error at c = 1
    np.testing.assert_allclose(recs[1.0], [0.22, -16.0], atol=1e-9)
    one_tap = CurvatureTask(c=1.0).evaluate(recs[1.0][None], np.random.default_rng(1), 4000)
    assert one_tap.mean() == pytest.approx(-1.3725, abs=5e-4)  # the optimum: -1.318
    # but not yet the ridge at c = 0.1 (docs/results.md 4.1.7 has the 100-episode runs)
    # (on the one-tap plateau, where thresholds up to a few hundredths tie to rounding)
    assert recs[0.1][0] <= 0.05 and recs[0.1][1] == pytest.approx(-12.0, abs=1e-9)
    # resumable: the saved state gives the same next trial and recommendation
    clone = make_optimiser("curve-bo", bounds, rng=9, n_init=6, candidates=41, **FIRST_BUILT)
    clone.load_state_dict(json.loads(json.dumps(opt.state_dict())))
    np.testing.assert_array_equal(clone.ask(), opt.ask())
    np.testing.assert_array_equal(clone.recommend(c=0.001), recs[0.001])


# BoTorch's posterior rounds the variance where the data pin an output down (a constant column)
@pytest.mark.filterwarnings("ignore:Negative variance values detected")
@pytest.mark.parametrize("noise", ["known", "fitted", "per-output"])
def test_curve_bo_marginals_are_botorchs_posterior(curvature, noise):
    """The shared-kernel closed form gives BoTorch's posterior at every candidate and output."""
    import torch

    opt = make_optimiser("curve-bo", Bounds(*curvature.param_bounds), rng=0, n_init=6,
                         candidates=41, noise=noise)  # fmt: skip
    optimise(curvature, opt, trials=12, seed=3)
    model = opt.fit()
    mean, var = opt._marginals(model)
    with torch.no_grad():
        post = model.posterior(torch.as_tensor(opt._candidates[:, None, :], dtype=torch.float64))
    np.testing.assert_allclose(mean, post.mean.reshape(mean.shape).numpy(), rtol=0, atol=1e-10)
    np.testing.assert_allclose(var, post.variance.reshape(var.shape).numpy(), rtol=0, atol=1e-9)
    # the taps' and the errors' lengthscales: one fit serves both unless the noise is known
    lengthscales = opt.lengthscales()
    assert lengthscales.shape == (2,) and np.all(lengthscales > 0)
    assert (lengthscales[0] == lengthscales[1]) == (noise != "known")


def test_pooling_the_first_tap_keeps_every_mean_and_removes_its_noise():
    """Decisions at tap 1 get the all-episode mean; the mean over the episodes is unchanged."""
    from activetouch.search.curve_bo import _pooled_first_tap

    p = np.array([[0.3, 0.5, np.nan], [0.1, 0.4, 0.7], [0.35, np.nan, np.nan]])
    ok = np.array([[False, True, False], [True, False, True], [True, False, False]])
    curves = ThresholdCurves.from_trajectories(p, ok, taps=[2, 3, 1], max_steps=3)
    # the padding (rows of fewer records) is not a probability reached
    np.testing.assert_array_equal(curves.highest, [0.5, 0.7, 0.35])
    thresholds = np.array([0.05, 0.32, 0.45])
    taps, correct, _ = curves.outcomes(thresholds)
    pooled_taps, pooled_error = _pooled_first_tap(curves, thresholds, taps, 1.0 - correct)
    np.testing.assert_allclose(pooled_taps.mean(axis=0), taps.mean(axis=0))
    np.testing.assert_allclose(pooled_error.mean(axis=0), (1.0 - correct).mean(axis=0))
    # at 0.05 all three decide at tap 1, one of them wrongly: each gets 1 tap and an error of 1/3
    np.testing.assert_allclose(pooled_taps[:, 0], 1.0)
    np.testing.assert_allclose(pooled_error[:, 0], 1 / 3)
    # at 0.32 only the third decides at tap 1 (rightly): each gets 1/3 tap and no error for it,
    # plus its own outcome if it decides later (both at tap 2, the second wrongly)
    np.testing.assert_allclose(pooled_taps[:, 1], [1 / 3 + 2, 1 / 3 + 2, 1 / 3])
    np.testing.assert_allclose(pooled_error[:, 1], [0.0, 1.0, 0.0])


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("noise", "poisson"),
        ("design", "thompson"),
        ("caution_over", "thresholds"),
        ("min_lengthscale", 0.0),
        ("min_lengthscale", 2.0),
        ("step_guard", -0.01),
        ("step_guard", 0.004),
        ("step_window", 0.0),
    ],
)
def test_curve_bo_refuses_an_unknown_choice(option, value):
    with pytest.raises(ValueError, match=option):
        make_optimiser("curve-bo", Bounds([0.01, -40.0], [0.999, 0.0]), **{option: value})


def test_per_output_fit_keeps_to_its_lengthscale_floor():
    """Data that favour a tiny lengthscale (white noise) get the floor, and only the floor."""
    import torch

    from activetouch.search.curve_bo import per_output_model

    rng = np.random.default_rng(3)
    x = torch.as_tensor(rng.random((60, 1)))
    y = rng.standard_normal((60, 2))
    y[:, 1] += np.sin(20 * x[:, 0].numpy()) * 5  # a wiggle of lengthscale about 0.05

    def lengthscale(floor: float) -> float:
        model = per_output_model(x, y, min_lengthscale=floor)
        return float(model.covar_module.base_kernel.lengthscale.detach().reshape(-1)[0])

    assert lengthscale(0.02) < 0.1
    assert lengthscale(0.1) == pytest.approx(0.1)


def test_noisier_episodes_get_larger_noise_weights():
    """Residuals smoothed over the box: the noisy half's episodes get the larger noise."""
    import torch

    from activetouch.search.curve_bo import (
        _episode_noise_weights,
        _per_output_marginals,
        per_output_model,
    )

    rng = np.random.default_rng(4)
    x = rng.random((80, 1))
    sd = np.where(x[:, 0] < 0.5, 0.1, 1.0)  # noise variance 100 times larger on the right
    y = np.sin(4 * x) + sd[:, None] * rng.standard_normal((80, 2))
    xt = torch.as_tensor(x)
    w = _episode_noise_weights(per_output_model(xt, y, 0.1), x, y)
    assert w.shape == (80,) and w.mean() == pytest.approx(1.0, abs=0.2)
    # smoothed with the fit's lengthscale (0.27 here), so a ramp rather than a step
    assert np.median(w[x[:, 0] > 0.6]) > 2 * np.median(w[x[:, 0] < 0.4])
    assert np.corrcoef(x[:, 0], w)[0, 1] > 0.9
    # the weighted fit trusts the quiet half more: a smaller posterior variance there
    quiet = np.array([[0.2]])
    _, var_equal = _per_output_marginals(per_output_model(xt, y, 0.1), quiet)
    _, var_weighted = _per_output_marginals(per_output_model(xt, y, 0.1, w), quiet)
    assert np.all(var_weighted < var_equal)
    # equal weights are the unweighted model
    mean_ones, var_ones = _per_output_marginals(per_output_model(xt, y, 0.1, np.ones(80)), quiet)
    mean_none, var_none = _per_output_marginals(per_output_model(xt, y, 0.1), quiet)
    np.testing.assert_allclose(mean_ones, mean_none, rtol=0, atol=1e-12)
    np.testing.assert_allclose(var_ones, var_none, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="weights"):
        per_output_model(xt, y, 0.1, np.zeros(80))


def test_leader_challenger_sends_every_other_trial_to_the_recommendation(curvature):
    bounds = Bounds(*curvature.param_bounds)
    opt = make_optimiser(
        "curve-bo", bounds, rng=0, n_init=4, candidates=21, design="leader-challenger"
    )
    optimise(curvature, opt, trials=4, seed=1)  # the initial design
    leader = opt.ask()
    # the recommendation's focal point, its episode run to the cap
    assert leader[0, 0] == 0.6 and leader[0, 1] == opt.recommend()[1]


def test_curve_bo_by_default_finds_the_ridge_from_24_episodes(curvature):
    """The default: per-output, heteroscedastic noise above a lengthscale floor, the step guard."""
    bounds = Bounds(*curvature.param_bounds)
    opt = make_optimiser("curve-bo", bounds, rng=0, n_init=6, candidates=41)
    optimise(curvature, opt, trials=24, seed=5)
    assert int(opt.curves.taps.sum()) == 221
    np.testing.assert_allclose(opt.lengthscales(), 0.1454, atol=1e-4)  # above the floor, 0.1
    # the posterior's pick is on the ridge (-24 to -16 mm) but at the step where a few episodes
    # never reach the threshold (0.38 at -18 mm); none of the 24 stalled near it, so the guard
    # lowers the threshold by 0.02 (results.md 4.1.13)
    rec = opt.recommend()
    np.testing.assert_allclose(rec, [0.36, -18.0], atol=1e-9)
    value = curvature.evaluate(rec[None], np.random.default_rng(1), 4000).mean()
    assert value == pytest.approx(-0.2195, abs=5e-4)  # the optimum: -0.2132
    unguarded = opt.recommend(step_guard=0.0)
    np.testing.assert_allclose(unguarded, [0.38, -18.0], atol=1e-9)
    value = curvature.evaluate(unguarded[None], np.random.default_rng(1), 4000).mean()
    assert value == pytest.approx(-0.2647, abs=5e-4)
    # one fit serves every c; the recommendations for other c come from it, guarded too
    model = opt.fit()
    assert opt.fit(c=0.001) is model
    assert opt.recommend(c=0.01)[0] == pytest.approx(0.38)
    assert opt.recommend(c=0.01, step_guard=0.0)[0] == pytest.approx(0.40)
    # a tap costs as much as an error: decide at once (the grid's lowest threshold, which the
    # guard cannot lower)
    np.testing.assert_allclose(opt.recommend(c=1.0), [0.01, -40.0], atol=1e-9)
    with pytest.raises(ValueError, match="step_guard"):
        opt.recommend(step_guard=0.001)  # less than half a grid step: no change at all


def test_curve_bo_sees_the_step_only_in_a_stalled_episode_near_and_just_above(curvature):
    """The guard's test: an episode within the lengthscale that stalled within the window above."""
    bounds = Bounds(*curvature.param_bounds)
    opt = make_optimiser("curve-bo", bounds, rng=0, n_init=6, candidates=41)
    optimise(curvature, opt, trials=24, seed=5)
    curves = opt.curves
    peak = curves.highest
    stalled = np.nonzero(curves.forced)[0]
    # two of the 24 ran to the step limit: at -7.9 mm (highest MAP probability 0.436) and -36 mm
    np.testing.assert_allclose(opt.X[stalled, 1], [-7.912, -36.0], atol=1e-3)
    np.testing.assert_allclose(peak[stalled], [0.4362, 0.4520], atol=1e-4)

    def seen(focal_point: float, threshold: float) -> bool:
        g = int(np.argmin(np.abs(opt._candidates[:, 0] * 40.0 - 40.0 - focal_point)))
        return opt._step_seen(g, threshold, opt.cost)

    assert seen(-8.0, 0.40)  # 0.436 lies in (0.40, 0.45]
    # near: within the kernel's half weight, 1.18 lengthscales (6.8 mm)
    assert seen(-10.0, 0.40) and seen(-14.0, 0.40)  # 2.1 and 6.1 mm away
    assert not seen(-15.0, 0.40)  # 7.1 mm
    assert not seen(-8.0, 0.44)  # it stalled below the threshold: the fit has counted it
    assert not seen(-8.0, 0.38)  # more than the window (0.05) above
    assert not seen(-18.0, 0.40)  # 10 mm away
    opt.step_window = 0.06
    assert seen(-8.0, 0.38)


def test_per_output_fit_maximises_each_outputs_marginal_likelihood():
    """Each output's signal variance is the exact maximiser of GPyTorch's marginal likelihood."""
    import torch
    from gpytorch.mlls import ExactMarginalLogLikelihood

    from activetouch.search.curve_bo import per_output_model

    rng = np.random.default_rng(2)
    x = torch.as_tensor(rng.random((40, 1)))
    f = np.sin(8 * x[:, 0].numpy())
    y = np.stack([f + 0.05 * rng.standard_normal(40), f + rng.standard_normal(40)], axis=1)
    model = per_output_model(x, y)
    noise = model.likelihood.noise.detach().reshape(-1).numpy()
    assert noise[0] < 0.05 < 0.5 < noise[1]  # standardised units: each output its own noise

    def loglik(scale: float) -> np.ndarray:
        model.train()
        with torch.no_grad():
            outputscale = model.covar_module.outputscale.clone()
            noise = model.likelihood.noise.clone()
            model.covar_module.outputscale = outputscale * scale
            model.likelihood.noise = noise * scale
            mll = ExactMarginalLogLikelihood(model.likelihood, model)
            value = mll(model(*model.train_inputs), model.train_targets).numpy()
            model.covar_module.outputscale, model.likelihood.noise = outputscale, noise
        model.eval()
        return value

    best = loglik(1.0)
    for scale in (0.8, 1.25):  # the whole covariance scaled: the profile's closed-form optimum
        assert np.all(loglik(scale) < best)
