"""BayesOpt built from parts: surrogate, acquisition, acquisition optimiser, evaluator."""

import numpy as np
import pytest
import torch
from botorch.acquisition.objective import ScalarizedPosteriorTransform
from search_toys import FailAfter, assert_same_result

from activetouch.search import BayesOpt, Bounds, benchmark, optimise
from activetouch.search.acquisition import UCB, Acquisition, Exploit, LogEI
from activetouch.search.acquisition_optimiser import Direct
from activetouch.search.gp_posterior import ClosedFormPosterior, _cholesky
from activetouch.search.surrogate import GPSurrogate

BOX = Bounds([-2.0, -1.0], [2.0, 3.0])


def bowl(x):
    return 4.0 - np.sum((x - [0.5, 1.0]) ** 2, axis=1) + np.sin(3 * x[:, 0])


def run(bo, steps):
    xs = []
    for _ in range(steps):
        x = bo.ask()
        bo.tell(x, bowl(x))
        xs.append(x[0])
    return np.array(xs)


def test_parts_passed_in_give_the_string_configurations_proposals_exactly():
    named = BayesOpt(BOX, acquisition="ucb", kappa=1.5, n_init=6, maxfun=200, rng=4)
    parts = BayesOpt(
        BOX,
        acquisition=UCB(kappa=1.5),
        optimiser=Direct(maxfun=200),
        surrogate=GPSurrogate("se"),
        n_init=6,
        rng=4,
    )
    np.testing.assert_array_equal(run(named, 9), run(parts, 9))
    assert parts.config != named.config  # the parts are named in the configuration
    assert parts.options["surrogate"]["surrogate"] == "GPSurrogate"


def test_botorch_evaluator_agrees_with_the_closed_form():
    closed = BayesOpt(BOX, acquisition=LogEI(xi=0.1), n_init=12, rng=1)
    torch_eval = BayesOpt(BOX, acquisition=LogEI(xi=0.1), n_init=12, evaluator="botorch", rng=1)
    run(closed, 12)
    run(torch_eval, 12)
    x = BOX.from_unit(np.random.default_rng(2).random((20, 2)))
    for a, b in zip(closed.posterior(x), torch_eval.posterior(x), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(
        closed.acquisition_function(x), torch_eval.acquisition_function(x), rtol=1e-5, atol=1e-7
    )
    np.testing.assert_allclose(closed.recommend(), torch_eval.recommend(), atol=1e-5)


def test_an_objective_over_two_outputs():
    # outcomes (x0 - 0.5)^2 and (x1 - 1)^2; the return is minus their sum
    objective = ScalarizedPosteriorTransform(torch.tensor([-1.0, -1.0], dtype=torch.float64))
    bo = BayesOpt(
        BOX,
        n_outputs=2,
        objective=objective,
        optimiser=Direct(maxfun=30, mean_starts=1),
        surrogate=GPSurrogate(refit_every=50),  # one (batched, two-output) fit, at n = 9
        n_init=9,
        rng=0,
    )
    assert bo.options["n_outputs"] == 2
    with pytest.raises(ValueError, match="outcomes"):
        bo.tell(bo.ask(), np.array([0.0]))
    for _ in range(10):
        x = bo.ask()
        out = (x - [0.5, 1.0]) ** 2
        bo.tell(x, -out.sum(axis=1), outcomes=out)
    model = bo._fit().model
    assert model.num_outputs == 2
    u = np.random.default_rng(1).random((5, 2))
    per_output = model.posterior(torch.tensor(u)).mean.detach().numpy()
    np.testing.assert_allclose(bo.posterior(BOX.from_unit(u))[0], -per_output.sum(axis=1))
    assert np.linalg.norm(bo.recommend() - [0.5, 1.0]) < 0.3
    with pytest.raises(ValueError, match="objective"):
        BayesOpt(BOX, n_outputs=2)


def test_refit_schedule_reuses_the_hyperparameters_between_fits():
    surrogate = GPSurrogate(refit_every=3)
    assert [surrogate.needs_fit(n, 10) for n in (10, 11, 12, 13)] == [False, False, False, True]
    growth = GPSurrogate(refit_growth=0.1)
    assert [growth.needs_fit(n, 100) for n in (100, 105, 110)] == [False, False, True]
    assert GPSurrogate().needs_fit(11, 10) and not GPSurrogate().needs_fit(10, 10)
    bo = BayesOpt(BOX, surrogate=surrogate, n_init=6, maxfun=100, rng=0)
    seen = []
    for _ in range(11):
        x = bo.ask()
        bo.tell(x, bowl(x))
        bo.recommend()
        seen.append((bo.n_observations, bo._hyper_n, tuple(bo.hyperparameters or ())))
    fits = [s for s in seen if s[0] >= 6]
    # n = 6 fits; 7 and 8 reuse its hyperparameters; 9 refits ...
    assert [s[1] for s in fits] == [6, 6, 6, 9, 9, 9]
    assert fits[0][2] == fits[1][2] == fits[2][2] != fits[3][2]


def test_a_scheduled_exploit_step_proposes_the_incumbent():
    class EveryOther(Acquisition):
        def build(self, model, context):
            return UCB().build(model, context)

        def closed_form(self, posterior, context):
            return UCB().closed_form(posterior, context)

        def for_step(self, n_observations, n_init):
            return Exploit() if (n_observations - n_init) % 2 else self

    bo = BayesOpt(BOX, acquisition=EveryOther(), n_init=6, maxfun=100, rng=0)
    run(bo, 7)
    np.testing.assert_array_equal(bo.ask()[0], bo.recommend())


def test_cholesky_falls_back_to_jitter_on_a_singular_matrix():
    k = np.ones((4, 4))  # rank 1: LAPACK's factorisation fails
    with pytest.warns(Warning, match="jitter"):
        chol = _cholesky(k)
    np.testing.assert_allclose(chol @ chol.T, k, atol=1e-6)


@pytest.mark.parametrize("batched", [False, True])
def test_the_lighter_schedule_resumes_exactly(tmp_path, batched):
    f = benchmark("branin")
    log = tmp_path / "bo.jsonl"

    def bo():
        return BayesOpt(
            f.bounds, n_init=4, maxfun=100, refit_growth=0.3, polish=False, batched=batched, rng=3
        )

    assert bo().options["refit_growth"] == 0.3 and "refit_growth" not in BayesOpt(BOX).options
    assert bo().options.get("batched", False) == batched and "batched" not in BayesOpt(BOX).options
    full = optimise(f, bo(), trials=10)
    with pytest.raises(RuntimeError):
        optimise(FailAfter(f, 7), bo(), trials=10, log=log)
    assert_same_result(full, optimise(f, bo(), trials=10, log=log))


@pytest.mark.parametrize("kernel", ["se", "nn"])
def test_steps_without_a_refit_extend_the_last_factor(kernel):
    bo = BayesOpt(BOX, kernel=kernel, n_init=8, maxfun=100, refit_growth=0.5, rng=2)
    run(bo, 11)  # refit at 8, then 9, 10, 11 reuse its hyperparameters
    s = bo._fit()
    assert bo._hyper_n == 8 and bo.n_observations == 11
    fresh = ClosedFormPosterior(s.model)
    assert fresh.extends(bo._base[1]) and not np.array_equal(fresh._linv, s.posterior._linv)
    u = np.random.default_rng(0).random((30, 2))
    for a, b in zip(s.posterior(u), fresh(u), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-10)


def test_the_posterior_mean_at_the_data_by_the_identity():
    bo = BayesOpt(BOX, n_init=8, rng=4)
    run(bo, 12)
    post = bo._fit().posterior
    np.testing.assert_allclose(
        post.train_mean(), post.mean_values(post.train_x), rtol=1e-9, atol=1e-9
    )
