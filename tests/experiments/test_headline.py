"""The headline (section 4.1.5) as this project reproduces it: slow, skipped by CI."""

import numpy as np
import pytest

from activetouch.experiments import TaskSpec, brute_force_optimum, learn


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_bo_ucb_with_100_trials_gives_the_documented_result(tmp_path):
    """Plain BO-UCB, 10 runs of 36 + 64 single-episode trials at c = 0.1 (docs/results.md 4.1).

    What the project claims today: 2 of the 10 runs are within 5% of the
    brute-force optimum (2 within 10%), with a mean return of -0.361
    (table row 4.1.5-bayes-ucb), short of the issue's headline of 8 of 10.
    The settings are those of ``benchmarks/chapter4.py --section 4.1``.
    Issue 16 replaces this with its new criterion once it is met.
    """
    spec = TaskSpec("curvature", {"c": 0.1})
    task = spec.task
    lo, hi = task.param_bounds
    grid = (np.linspace(lo[0], hi[0], 20), np.linspace(lo[1], hi[1], 40))
    optimum = brute_force_optimum(
        task, grid, 100, np.random.default_rng(1), refine=10, refine_samples=20_000
    )
    summary = learn(
        spec,
        "bayes-ucb",
        tmp_path,
        trials=100,
        init=36,
        runs=10,
        seed=0,
        evaluate=20_000,
        progress=False,
    )
    returns = summary.returns()
    report = f"optimum {optimum.value:.3f}; returns {np.round(returns, 3).tolist()}"
    assert int(optimum.within(returns).sum()) == 2, report
    assert int(optimum.within(returns, 0.1).sum()) == 2, report
    assert float(np.mean(returns)) == pytest.approx(-0.361, abs=5e-4), report
