import math

import numpy as np
import pytest
import torch
from botorch.acquisition.analytic import (
    LogExpectedImprovement,
    LogProbabilityOfImprovement,
    UpperConfidenceBound,
    _log_ei_helper,
)

from activetouch.search import BayesOpt, Bounds, Noisy, benchmark, optimise
from activetouch.search.bayesopt import log_expected_improvement, stratified_design

BOX = Bounds([-2.0, -1.0], [2.0, 3.0])


def bowl(x):
    return 4.0 - np.sum((x - [0.5, 1.0]) ** 2, axis=1)


def fitted(n=20, seed=0, **options):
    bo = BayesOpt(BOX, n_init=n, maxfun=300, rng=seed, **options)
    for _ in range(n):
        x = bo.ask()
        bo.tell(x, bowl(x) + np.sin(3 * x[:, 0]))
    return bo


def test_stratified_design_grid_and_latin_hypercube():
    rng = np.random.default_rng(1)
    u = stratified_design(36, 2, rng)
    assert sorted(map(tuple, np.floor(u * 6).astype(int).tolist())) == [
        (i, j) for i in range(6) for j in range(6)
    ]
    u = stratified_design(27, 3, rng)
    assert len({tuple(c) for c in np.floor(u * 3).astype(int).tolist()}) == 27
    u = stratified_design(10, 4, rng)  # not a perfect power: Latin hypercube
    for j in range(4):
        assert sorted(np.floor(u[:, j] * 10).astype(int).tolist()) == list(range(10))
    assert np.all((u >= 0) & (u < 1))
    # Random order, so a run stopped early is still spread out.
    assert not np.array_equal(np.argsort(u[:, 0]), np.arange(10))


def test_initial_design_is_asked_in_order_and_recommend_is_the_best_so_far():
    bo = BayesOpt(BOX, n_init=9, rng=2)
    cells = set()
    for k in range(9):
        x = bo.ask()
        np.testing.assert_array_equal(x[0], bo.design[k])
        cells.add(tuple(np.floor(BOX.to_unit(x[0]) * 3).astype(int)))
        bo.tell(x, bowl(x))
        if k < 8:
            np.testing.assert_array_equal(bo.recommend(), bo.X[np.argmax(bo.y)])
    assert len(cells) == 9
    # Once the design is complete the recommendation comes from the response surface.
    rec = bo.recommend()
    assert bo.posterior(rec[None, :])[0][0] >= bo.posterior(bo.X)[0].max()
    uniform = BayesOpt(BOX, n_init=9, init="uniform", rng=2)
    assert np.all(BOX.contains(uniform.design))


def test_log_ei_matches_botorch_over_a_wide_range():
    z = np.concatenate([-np.logspace(-3, 4, 200), np.linspace(-5, 8, 200)])
    expected = _log_ei_helper(torch.tensor(z, dtype=torch.float64)).numpy()
    np.testing.assert_allclose(log_expected_improvement(z), expected, rtol=1e-10)


@pytest.mark.parametrize("kernel", ["se", "matern52", "nn"])
@pytest.mark.parametrize("mean", ["zero", "constant"])
def test_closed_form_posterior_matches_botorch(kernel, mean):
    bo = fitted(kernel=kernel, mean=mean)
    x = BOX.from_unit(np.random.default_rng(3).random((50, 2)))
    mu, sd = bo.posterior(x)
    post = bo._fit().model.posterior(torch.tensor(BOX.to_unit(x))[:, None, :])
    np.testing.assert_allclose(mu, post.mean.detach().numpy().ravel(), rtol=1e-8, atol=1e-9)
    ref_sd = post.variance.clamp_min(1e-12).sqrt().detach().numpy().ravel()
    np.testing.assert_allclose(sd, ref_sd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("kernel", ["se", "matern52", "nn"])
@pytest.mark.parametrize("mean", ["zero", "constant"])
def test_posterior_mean_gradient_matches_botorch_autograd(kernel, mean):
    bo = fitted(kernel=kernel, mean=mean)
    s = bo._fit()
    # the training points themselves too: the Matern gradient must be finite at r = 0
    u = np.vstack([np.random.default_rng(5).random((30, 2)), s.posterior.train_x[:3]])
    mu, grad = s.posterior.mean(u)
    x = torch.tensor(u, requires_grad=True)
    ref = s.model.posterior(x[:, None, :]).mean.sum()
    (ref_grad,) = torch.autograd.grad(ref, x)
    np.testing.assert_allclose(mu, s.posterior(u)[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(grad, ref_grad.numpy(), rtol=1e-7, atol=1e-8)
    assert np.all(np.isfinite(grad))


@pytest.mark.parametrize("acquisition", ["ei", "pi", "ucb", "gp-ucb"])
def test_closed_form_acquisitions_match_botorch(acquisition):
    bo = fitted(acquisition=acquisition, xi=0.1, kappa=1.5)
    s = bo._fit()
    x = BOX.from_unit(np.random.default_rng(4).random((40, 2)))
    ours = bo.acquisition_function(x)
    best_f = bo._incumbent(s)[1] + 0.1 * s.posterior.y_std
    ref = {
        "ei": lambda: LogExpectedImprovement(s.model, best_f=best_f),
        "pi": lambda: LogProbabilityOfImprovement(s.model, best_f=best_f),
        "ucb": lambda: UpperConfidenceBound(s.model, beta=1.5**2),
        "gp-ucb": lambda: UpperConfidenceBound(s.model, beta=bo.beta()),
    }[acquisition]()
    with torch.no_grad():
        theirs = ref(torch.tensor(BOX.to_unit(x))[:, None, :]).numpy()
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-8)


def test_xi_is_in_standard_deviations_of_the_returns():
    bo = fitted(acquisition="pi", xi=0.5)
    s = bo._fit()
    y_std = np.std(bo.y, ddof=1)
    assert bo._best_f(s) == pytest.approx(bo._incumbent(s)[1] + 0.5 * y_std, rel=1e-12)


def test_ucb_beta_and_the_gp_ucb_schedule():
    assert BayesOpt(BOX, acquisition="ucb", kappa=2.5).beta() == 6.25
    bo = fitted(n=12, acquisition="gp-ucb", delta=0.2, nu=0.5)
    t, d = 13, 2
    tau = 2 * math.log(t ** (d / 2 + 2) * math.pi**2 / (3 * 0.2))
    assert bo.beta() == pytest.approx(0.5 * tau, rel=1e-14)


def test_incumbent_and_recommendation_are_the_posterior_mean_argmax():
    bo = fitted(n=25)
    rec = bo.recommend()
    grid = np.array(np.meshgrid(np.linspace(-2, 2, 161), np.linspace(-1, 3, 161))).reshape(2, -1).T
    top = bo.posterior(rec[None, :])[0][0]
    assert top >= bo.posterior(grid)[0].max() - 1e-6
    assert top >= bo.posterior(bo.X)[0].max()
    _, value = bo._incumbent(bo._fit())
    assert value == pytest.approx(top, rel=1e-12)


def test_with_noisy_returns_the_incumbent_is_not_the_best_sample():
    # Noise sd 1.0 on the paraboloid (Table A.6): the luckiest sample is a poor guide.
    f = Noisy(benchmark("paraboloid"), 1.0)
    errors = []
    for seed in range(4):
        bo = BayesOpt(f.bounds, n_init=64, rng=seed)
        rng = np.random.default_rng(5 + seed)
        for _ in range(64):
            x = bo.ask()
            bo.tell(x, np.array([f(x[0], rng)]))
        best_sample = bo.X[np.argmax(bo.y)]
        errors.append(f.residual_error(bo.recommend()))
        assert errors[-1] < f.residual_error(best_sample)
    assert np.mean(errors) < 0.4


def test_tell_accepts_any_points_inside_the_bounds():
    bo = BayesOpt(BOX, n_init=4, rng=0)
    x = np.array([[0.0, 0.0], [1.0, 2.0], [-1.0, 0.5]])
    bo.tell(x, bowl(x))
    assert bo.n_observations == 3
    assert bo.ask().shape == (1, 2)  # still in the design: 3 < 4
    with pytest.raises(ValueError, match="inside"):
        bo.tell(np.array([[0.0, 3.5]]), np.array([0.0]))
    with pytest.raises(ValueError, match="at least 2 observations"):
        BayesOpt(BOX, rng=0).posterior([[0.0, 0.0]])


@pytest.mark.parametrize("dim", [1, 3])
def test_any_dimension(dim):
    f = benchmark("paraboloid", dim=dim)
    bo = BayesOpt(f.bounds, n_init=4 * dim, maxfun=200 * dim, rng=1)
    r = optimise(f, bo, trials=6 * dim + 6)
    assert np.all(f.bounds.contains(r.thetas))
    assert f.residual_error(r.recommendation) < 0.5


@pytest.mark.parametrize("acquisition", ["ei", "ucb"])
def test_optimize_acqf_path(acquisition):
    f = benchmark("paraboloid")
    bo = BayesOpt(f.bounds, acquisition=acquisition, optimiser="botorch", n_init=9, rng=0)
    r = optimise(f, bo, trials=20)
    assert f.residual_error(r.recommendation) < 0.1


def test_torch_threads_are_restored():
    before = torch.get_num_threads()
    bo = fitted(n=6, torch_threads=1)
    bo.ask()
    assert torch.get_num_threads() == before


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"acquisition": "poi"}, "acquisition"),
        ({"optimiser": "cmaes"}, "optimiser"),
        ({"kernel": "rq"}, "kernel"),
        ({"mean": "linear"}, "mean"),
        ({"init": "sobol"}, "init"),
        ({"xi": -0.1}, "xi"),
        ({"kappa": 0.0}, "kappa"),
        ({"delta": 1.0}, "delta"),
        ({"n_init": 1}, "n_init"),
        ({"maxfun": 5}, "maxfun"),
        ({"min_noise": 0.0}, "min_noise"),
        ({"mll_ftol": -1.0}, "mll_ftol"),
    ],
)
def test_option_checks(options, match):
    with pytest.raises(ValueError, match=match):
        BayesOpt(BOX, **options)


ACCEPTANCE = [
    pytest.param(acq, name, seed, marks=[pytest.mark.slow] if seed else [])
    for acq in ("pi", "ei")
    for name in ("paraboloid", "branin")
    for seed in range(3)
]


@pytest.mark.parametrize(("acquisition", "name", "seed"), ACCEPTANCE)
def test_acceptance_pi_and_ei_within_100_trials(acquisition, name, seed):
    # Table A.3: residual error < 0.05 after 36 stratified + 64 Bayesian trials, noise-free.
    f = benchmark(name)
    result = optimise(f, BayesOpt(f.bounds, acquisition=acquisition, rng=seed), trials=100)
    assert f.residual_error(result.recommendation) < 0.05
