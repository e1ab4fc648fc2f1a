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
100 episodes used; the last one is not BO-UCB but the optimiser of threshold
curves (``curve-bo``, :class:`~activetouch.search.curve_bo.ThresholdCurveBO`),
which also reports the returns of its recommendations for c = 1, 0.01, 0.001
from the same runs.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from activetouch.experiments import TaskSpec
from activetouch.experiments.brute_force import grid_returns
from activetouch.search import BayesOpt, Bounds
from activetouch.search.curve_bo import ThresholdCurveBO

OPTIMUM = -0.2132
OTHER_C = (1.0, 0.01, 0.001)
VARIANTS = {
    "ucb": {},
    "exploit every 2nd trial": {"exploit_every": 2},
    "exploit every 3rd trial": {"exploit_every": 3},
    "exploit the last 32 trials": {"exploit_last": 32},
    "model sees max(return, -1.5)": {"clip": -1.5},
    "model sees returns clipped at their 20% quantile": {"clip_quantile": 0.2},
    "every fit from the priors (no warm start)": {"cold": True},
    "the neural-network covariance (kernel='nn')": {"kernel": "nn"},
    "noisy expected improvement (BoTorch qLogNEI)": {"qnei": True},
    "curve-bo (threshold curves, docs/results.md 4.1.7)": {"curves": True},
}


class Variant(BayesOpt):
    """BO-UCB with one option changed: trial allocation, training data, model or acquisition."""

    def __init__(self, bounds: Bounds, variant: dict, **options) -> None:
        super().__init__(bounds, acquisition="ucb", **options)
        self.variant = variant

    def _ask(self) -> np.ndarray:
        n, v = self.n_observations, self.variant
        k = n - self.n_init
        exploit = n >= self.n_init and (
            ("exploit_every" in v and k % v["exploit_every"] == v["exploit_every"] - 1)
            or ("exploit_last" in v and n >= 100 - v["exploit_last"])
        )
        if exploit:
            return self.bounds.from_unit(self._incumbent(self._fit())[0])[None, :]
        return super()._ask()

    def _maximise_acquisition(self, s) -> np.ndarray:
        if not self.variant.get("qnei"):
            return super()._maximise_acquisition(s)
        # Picheny et al. (2013), whom the dissertation cites for noisy BO: an improvement
        # criterion that integrates over the noisy incumbent instead of plugging it in
        from botorch.acquisition import qLogNoisyExpectedImprovement

        baseline = s.model.train_inputs[0]
        return self._optimize_acqf(qLogNoisyExpectedImprovement(s.model, X_baseline=baseline))

    def _fit(self):
        if self._surrogate is None and self.variant.get("cold"):
            self._hyper = None
        if self._surrogate is not None or not {"clip", "clip_quantile"} & set(self.variant):
            return super()._fit()
        y = self.y
        level = self.variant.get("clip")
        if level is None:
            level = float(np.quantile(y, self.variant["clip_quantile"]))
        self.y = np.maximum(y, level)
        try:
            return super()._fit()
        finally:
            self.y = y


def one_run(variant: dict, seed: int) -> tuple[float, np.ndarray, float, float, int, dict]:
    """One run: its return, lengthscales, shares of trials on the plateau and the ridge, taps.

    Every episode runs through ``task.curves``, whose episodes and returns are those of
    ``task.objective`` with the same generator, so that the taps of every variant are counted.
    The last item holds, for curve-bo, the returns of its recommendations for the other c.
    """
    import torch

    torch.set_num_threads(1)
    task = TaskSpec("curvature", {"c": 0.1}).task
    bounds = Bounds(*task.param_bounds)
    if variant.get("curves"):
        bo = ThresholdCurveBO(bounds, rng=seed, cost=task.c)
    else:
        kernel = variant.get("kernel", "se")
        bo = Variant(bounds, variant, n_init=36, kernel=kernel, rng=seed)
    rng = np.random.default_rng(1000 + seed)
    taps = 0
    for _ in range(100):
        x = bo.ask()
        curves, returns = task.curves(x, [rng])
        taps += int(curves.taps.sum())
        if variant.get("curves"):
            bo.observe(curves)
        bo.tell(x, returns)
    rec = bo.recommend()
    value = float(grid_returns(task, rec[None, :], 5000, np.random.default_rng(7))[0].mean())
    plateau = float(np.mean(bo.X[:, 0] < 0.2))
    ridge = float(
        np.mean((bo.X[:, 0] > 0.28) & (bo.X[:, 0] < 0.48) & (bo.X[:, 1] > -28) & (bo.X[:, 1] < -14))
    )
    by_c = {}
    if variant.get("curves"):
        for c in OTHER_C:
            other = TaskSpec("curvature", {"c": c}).task
            theta = bo.recommend(c=c)[None, :]
            by_c[c] = float(grid_returns(other, theta, 5000, np.random.default_rng(7))[0].mean())
        # the GP over the focal point: its one lengthscale, for both columns
        lengthscales = np.repeat(bo.fit().covar_module.lengthscale.flatten()[0].item(), 2)
    else:
        # the input lengthscales: the last two before the noise (the nn kernel's bias first)
        lengthscales = np.array(bo._hyper[-3:-1])
    return value, lengthscales, plateau, ridge, taps, by_c


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", help="run the variants whose name contains this text")
    args = parser.parse_args()
    chosen = {k: v for k, v in VARIANTS.items() if args.only is None or args.only in k}
    if not chosen:
        parser.error(f"no variant's name contains {args.only!r}")
    with ProcessPoolExecutor(args.workers) as pool:
        for name, variant in chosen.items():
            res = list(pool.map(one_run, [variant] * args.runs, range(args.runs)))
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
