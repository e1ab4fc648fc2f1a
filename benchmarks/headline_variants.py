"""Variants of BO-UCB on the headline problem (curvature, c = 0.1, 36 + 64 single-sample trials).

Run by hand, from the project root (30 s to 2 min per variant on 2 processes):

    .venv/bin/python benchmarks/headline_variants.py
    .venv/bin/python benchmarks/headline_variants.py --only qLogNEI

Each variant runs 10 seeds and scores each recommendation with 5,000 fresh
episodes; it prints how many land within 5% and 10% of the brute-force
optimum (-0.2132, docs/results.md), and the fitted lengthscales and the
share of trials on the one-tap plateau (threshold < 0.2) and on the ridge
around the optimum. The variants probe the two explanations of section 4.1
of docs/results.md: the allocation of trials (exploiting the current
recommendation) and the dynamic range of the returns (the model sees
returns clipped from below, at a level that leaves the expected return of
every region that is better than -1.1 unchanged), and two about the fit
(every marginal-likelihood fit starts from the priors instead of the
previous trial's hyperparameters, which can keep it in one mode; the
dissertation's other covariance, the non-stationary neural-network kernel,
whose sigmoids suit a plateau next to a step), and one about the
acquisition (BoTorch's noisy expected improvement, one of the criteria for
noisy objectives of Picheny et al. 2013). Every variant reports the taps its
100 episodes used; the last seven are not BO-UCB but the optimiser of threshold
curves (``curve-bo``, :class:`~activetouch.search.curve_bo.ThresholdCurveBO`)
in its default configuration (docs/results.md 4.1.13), in the defaults of
4.1.12, 4.1.11 and 4.1.9 and in three others measured in docs/results.md 4.1.7
and 4.1.8 (``--only curve-bo`` runs the seven; ``headline_step_guard.py`` scores
the first two exactly); they also report the returns of their
recommendations for c = 1, 0.01, 0.001 from the same runs. For curve-bo the
lengthscales column holds the taps' and the errors' GPs' (equal unless
``noise="known"``).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from activetouch.experiments import TaskSpec
from activetouch.experiments.brute_force import grid_returns
from activetouch.search import BayesOpt, Bounds
from activetouch.search.acquisition import (
    UCB,
    Acquisition,
    AcquisitionContext,
    BoTorchAcquisition,
    Exploit,
)
from activetouch.search.acquisition_optimiser import OptimizeAcqf
from activetouch.search.curve_bo import ThresholdCurveBO
from activetouch.search.surrogate import GPSurrogate, Surrogate

OPTIMUM = -0.2132
OTHER_C = (1.0, 0.01, 0.001)


class ExploitSchedule(Acquisition):
    """UCB, except on some steps, which propose the incumbent (the posterior-mean maximiser)."""

    def __init__(self, every: int | None = None, last: int | None = None, trials: int = 100):
        self.ucb, self.every, self.last, self.trials = UCB(), every, last, trials

    def build(self, model, context: AcquisitionContext):
        return self.ucb.build(model, context)

    def closed_form(self, posterior, context: AcquisitionContext):
        return self.ucb.closed_form(posterior, context)

    def for_step(self, n_observations: int, n_init: int) -> Acquisition:
        k = n_observations - n_init
        if (self.every and k % self.every == self.every - 1) or (
            self.last and n_observations >= self.trials - self.last
        ):
            return Exploit()
        return self


class ClippedReturns(Surrogate):
    """A surrogate fitted to returns clipped from below, at a level or at a quantile."""

    def __init__(self, level: float | None = None, quantile: float | None = None):
        self.inner, self.level, self.quantile = GPSurrogate(), level, quantile

    def fit(self, train_x, train_y, hyperparameters, refit):
        level = self.level
        if level is None:
            level = float(np.quantile(train_y.numpy(), self.quantile))
        return self.inner.fit(train_x, train_y.clamp_min(level), hyperparameters, refit)

    def hyperparameters(self, model):
        return self.inner.hyperparameters(model)


def noisy_expected_improvement(model, context: AcquisitionContext):
    # Picheny et al. (2013), whom the dissertation cites for noisy BO: an improvement
    # criterion that integrates over the noisy incumbent instead of plugging it in
    from botorch.acquisition import qLogNoisyExpectedImprovement

    return qLogNoisyExpectedImprovement(model, X_baseline=model.train_inputs[0])


# each variant is BO-UCB with one part of BayesOpt configured differently
VARIANTS = {
    "ucb": {},
    "exploit every 2nd trial": {"acquisition": ExploitSchedule(every=2)},
    "exploit every 3rd trial": {"acquisition": ExploitSchedule(every=3)},
    "exploit the last 32 trials": {"acquisition": ExploitSchedule(last=32)},
    "model sees max(return, -1.5)": {"surrogate": ClippedReturns(level=-1.5)},
    "model sees returns clipped at their 20% quantile": {"surrogate": ClippedReturns(quantile=0.2)},
    "every fit from the priors (no warm start)": {"surrogate": GPSurrogate(warm_start=False)},
    "the neural-network covariance (kernel='nn')": {"kernel": "nn"},
    "noisy expected improvement (BoTorch qLogNEI)": {
        "acquisition": BoTorchAcquisition(noisy_expected_improvement, name="qLogNEI"),
        "optimiser": OptimizeAcqf(),
    },
    "curve-bo (the default: per-output heteroscedastic noise with a lengthscale floor of 0.1, "
    "leader-challenger design, pooled first tap, step guard; 4.1.13)": {"curves": {}},
    # the earlier defaults and variants, each without the step guard, which they predate
    "curve-bo without the step guard (the default of 4.1.12)": {"curves": {"step_guard": 0.0}},
    "curve-bo with one noise level per output (the default of 4.1.11)": {
        "curves": {"heteroscedastic": False, "step_guard": 0.0}
    },
    "curve-bo with one noise level per output and no lengthscale floor (the default of 4.1.9)": {
        "curves": {"heteroscedastic": False, "min_lengthscale": 0.02, "step_guard": 0.0}
    },
    "curve-bo as first built (fitted noise, UCB design; 4.1.7)": {
        "curves": {"noise": "fitted", "design": "ucb", "pool_first_tap": False, "step_guard": 0.0}
    },
    "curve-bo, fitted noise, leader-challenger design, pooled first tap (4.1.8)": {
        "curves": {
            "noise": "fitted",
            "design": "leader-challenger",
            "pool_first_tap": True,
            "step_guard": 0.0,
        }
    },
    "curve-bo, known noise, leader-challenger design (4.1.8)": {
        "curves": {
            "noise": "known",
            "design": "leader-challenger",
            "pool_first_tap": False,
            "step_guard": 0.0,
        }
    },
}


def one_run(variant: str, seed: int) -> tuple[float, np.ndarray, float, float, int, dict]:
    """One run: its return, lengthscales, shares of trials on the plateau and the ridge, taps.

    Every episode runs through ``task.curves``, whose episodes and returns are those of
    ``task.objective`` with the same generator, so that the taps of every variant are counted.
    The last item holds, for curve-bo, the returns of its recommendations for the other c.
    """
    import torch

    torch.set_num_threads(1)
    task = TaskSpec("curvature", {"c": 0.1}).task
    bounds = Bounds(*task.param_bounds)
    curves_bo = "curves" in VARIANTS[variant]
    if curves_bo:
        bo = ThresholdCurveBO(bounds, rng=seed, cost=task.c, **VARIANTS[variant]["curves"])
    else:
        bo = BayesOpt(bounds, n_init=36, rng=seed, **{"acquisition": "ucb", **VARIANTS[variant]})
    rng = np.random.default_rng(1000 + seed)
    taps = 0
    for _ in range(100):
        x = bo.ask()
        curves, returns = task.curves(x, [rng])
        taps += int(curves.taps.sum())
        if curves_bo:
            bo.observe(curves)
        bo.tell(x, returns)
    rec = bo.recommend()
    value = float(grid_returns(task, rec[None, :], 5000, np.random.default_rng(7))[0].mean())
    plateau = float(np.mean(bo.X[:, 0] < 0.2))
    ridge = float(
        np.mean((bo.X[:, 0] > 0.28) & (bo.X[:, 0] < 0.48) & (bo.X[:, 1] > -28) & (bo.X[:, 1] < -14))
    )
    by_c = {}
    if curves_bo:
        for c in OTHER_C:
            other = TaskSpec("curvature", {"c": c}).task
            theta = bo.recommend(c=c)[None, :]
            by_c[c] = float(grid_returns(other, theta, 5000, np.random.default_rng(7))[0].mean())
        # the GPs over the focal point: the lengthscales of the taps' and the errors' outputs
        lengthscales = bo.lengthscales()
    else:
        # the input lengthscales: the last two before the noise (the nn kernel's bias first)
        lengthscales = np.array(bo.hyperparameters[-3:-1])
    return value, lengthscales, plateau, ridge, taps, by_c


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", help="run the variants whose name contains this text")
    parser.add_argument("--first-seed", type=int, default=0, help="seeds first..first+runs-1")
    args = parser.parse_args()
    chosen = [k for k in VARIANTS if args.only is None or args.only in k]
    if not chosen:
        parser.error(f"no variant's name contains {args.only!r}")
    with ProcessPoolExecutor(args.workers) as pool:
        for name in chosen:
            seeds = range(args.first_seed, args.first_seed + args.runs)
            res = list(pool.map(one_run, [name] * args.runs, seeds))
            values = np.array([r[0] for r in res])
            ls = np.array([r[1] for r in res])
            short = OPTIMUM - values
            by_c = "".join(
                f"; c = {c}: mean return {np.mean([r[5][c] for r in res]):.4f}"
                for c in OTHER_C
                if res[0][5]
            )
            print(
                f"{name}: within 5% {int(np.sum(short <= 0.05 * abs(OPTIMUM)))}, "
                f"10% {int(np.sum(short <= 0.1 * abs(OPTIMUM)))} of {args.runs}; "
                f"mean return {values.mean():.4f}, worst {values.min():.4f}; "
                f"taps per run {np.mean([r[4] for r in res]):.0f}{by_c}; "
                f"lengthscales (threshold, focal point) "
                f"median {np.median(ls[:, 0]):.2f}, {np.median(ls[:, 1]):.2f}; trials on the "
                f"plateau {np.mean([r[2] for r in res]):.0%}, on the ridge "
                f"{np.mean([r[3] for r in res]):.0%}",
                flush=True,
            )


if __name__ == "__main__":
    main()
