"""Capture the default Bayesian-optimisation schedule bit for bit, or compare with a capture.

    python benchmarks/bayesopt_golden.py capture.npz               # write
    python benchmarks/bayesopt_golden.py after.npz capture.npz     # write and compare

Ten configurations (EI, PI, UCB, GP-UCB; SE, Matern-5/2 and NN kernels; the
constant mean; DIRECT and ``optimize_acqf``), 24 steps each on Branin-Hoo
from 8 stratified points: every candidate, recommendation, posterior mean
and sd at the candidate, acquisition value and hyperparameter. A change
meant to keep the default schedule's computation must leave the arrays equal
(same machine and libraries: BLAS and LAPACK builds round differently).
"""

from __future__ import annotations

import sys

import numpy as np

from activetouch.search import BayesOpt, benchmark

CONFIGS = (
    {"acquisition": "ei"},
    {"acquisition": "pi"},
    {"acquisition": "ucb"},
    {"acquisition": "gp-ucb"},
    {"kernel": "matern52"},
    {"kernel": "nn"},
    {"mean": "constant"},
    {"optimiser": "botorch"},
    {"acquisition": "ucb", "kernel": "matern52"},
    {"acquisition": "pi", "mean": "constant"},
)


def capture(steps: int = 24, n_init: int = 8) -> dict[str, np.ndarray]:
    f = benchmark("branin")
    rng = np.random.default_rng(0)
    out = {}
    for i, config in enumerate(CONFIGS):
        bo = BayesOpt(f.bounds, n_init=n_init, rng=i, **config)
        rows = []
        for step in range(steps):
            x = bo.ask()
            bo.tell(x, np.array([f(t, rng) for t in x]))
            r = bo.recommend()
            model = [[0.0] * 6]
            if step >= n_init:
                mean, sd = bo.posterior(x)
                model = [mean, sd, bo.acquisition_function(x), bo.hyperparameters or []]
            rows.append(np.concatenate([x[0], r, *model]))
        out[str(i)] = np.concatenate(rows)
    return out


def main() -> None:
    if len(sys.argv) not in (2, 3):
        raise SystemExit(__doc__)
    out = capture()
    np.savez(sys.argv[1], **out)
    if len(sys.argv) == 3:
        ref = np.load(sys.argv[2])
        differ = [CONFIGS[int(k)] for k in out if not np.array_equal(out[k], ref[k])]
        print(f"configurations that differ: {differ}" if differ else "bit-identical")


if __name__ == "__main__":
    main()
