"""The headline (section 4.1.5) as this project reproduces it: slow, skipped by CI."""

import numpy as np
import pytest

from activetouch.experiments import TaskSpec, brute_force_optimum, learn


def headline_optimum(task):
    """The brute-force optimum of ``benchmarks/chapter4.py --section 4.1``."""
    lo, hi = task.param_bounds
    grid = (np.linspace(lo[0], hi[0], 20), np.linspace(lo[1], hi[1], 40))
    return brute_force_optimum(
        task, grid, 100, np.random.default_rng(1), refine=10, refine_samples=20_000
    )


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
    optimum = headline_optimum(spec.task)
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


@pytest.mark.slow
@pytest.mark.timeout(7200)
@pytest.mark.xfail(
    strict=True,
    reason=(
        "not met (docs/results.md 4.1.10, 4.1.13): on these seeds curve-bo's mean is -0.2375 and "
        "its worst run -0.278; an oracle at a best focal point meets the criterion in only "
        "55-90% of 10-run sets"
    ),
)
def test_curve_bo_meets_the_criterion_of_issue_16(tmp_path):
    """curve-bo's default, 10 runs of 100 single episodes at c = 0.1 (docs/results.md 4.1.13).

    Issue 16's criterion: the mean return of the 10 runs within 10% of the
    brute-force optimum, the worst within 25%, at least 4 of 10 within 5%,
    using at most 1.5 times the taps of plain BO-UCB (about 615 per run on
    the seeds of ``benchmarks/headline_variants.py``); and from the same
    runs, the recommendations for c = 1, 0.01 and 0.001 beat the mean
    returns of dedicated 36 + 64 BO-UCB runs (table rows 4.1.6-ucb-c*).
    The seeds here (``learn``'s, from seed 0) were not used to design the
    default (18 December 2026, heteroscedastic with the lengthscale floor and
    the step guard: 6 of 10 within 5%, mean -0.2375, worst -0.278, 761 taps
    per run; without the guard: 5 of 10, -0.241, -0.280; with the floor only:
    4 of 10, -0.250, -0.302, 716 taps; with neither: 1 of 10, -0.302, -0.372,
    913 taps).
    """
    spec = TaskSpec("curvature", {"c": 0.1})
    optimum = headline_optimum(spec.task)
    results: list = []
    summary = learn(
        spec,
        "curve-bo",
        tmp_path,
        trials=100,
        runs=10,
        seed=0,
        evaluate=20_000,
        progress=False,
        results=results,
    )
    returns = summary.returns()
    taps = [int(r.optimiser.curves.taps.sum()) for r in results]
    report = f"optimum {optimum.value:.4f}; returns {np.round(returns, 4).tolist()}; taps {taps}"
    assert np.mean(taps) <= 1.5 * 615, report
    assert bool(optimum.within([float(np.mean(returns))], 0.1)[0]), report
    assert bool(optimum.within([float(np.min(returns))], 0.25)[0]), report
    assert int(optimum.within(returns).sum()) >= 4, report
    dedicated = {1.0: -2.421, 0.01: -0.137, 0.001: -0.244}
    for c, ucb in dedicated.items():
        other = TaskSpec("curvature", {"c": c}).task
        thetas = np.array([r.optimiser.recommend(c=c) for r in results])
        fresh = [
            float(other.evaluate(t[None], np.random.default_rng(7), 20_000).mean()) for t in thetas
        ]
        assert np.mean(fresh) > ucb, (c, fresh)
