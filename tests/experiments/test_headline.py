"""The dissertation's headline (section 4.1.5), as issue 5 states it: slow, skipped by CI."""

import numpy as np
import pytest

from activetouch.experiments import TaskSpec, brute_force_optimum, learn


@pytest.mark.slow
def test_bo_ucb_with_100_trials_is_within_5_percent_in_8_of_10_runs(tmp_path):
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
    within = int(optimum.within(summary.returns()).sum())
    assert within >= 8, (
        f"{within} of 10 runs within 5% of the optimum {optimum.value:.3f}; "
        f"returns {np.round(summary.returns(), 3).tolist()}"
    )
