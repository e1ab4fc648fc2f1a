"""Time a 36 + 64 trial Bayesian optimisation run in 2-D, with DIRECT and with optimize_acqf.

    python benchmarks/bayesopt.py                       # EI on Branin-Hoo, 3 repeats
    python benchmarks/bayesopt.py --acquisitions ei pi ucb gp-ucb --function paraboloid
    python benchmarks/bayesopt.py --kernels se nn --optimisers direct

Each run is ``optimise(f, BayesOpt(...), trials=100)``: 36 stratified initial
trials, then 64 trials that each refit the GP (``fit_gpytorch_mll``) and
maximise the acquisition. The dissertation's MATLAB code needed about 75 s
per 100 trials (table A.4); the target here is under 15 s. CPU time
(``time.process_time``) is printed too: on a shared machine it is the figure
that other processes disturb least.
"""

import argparse
import os
import platform
import time

import numpy as np
import torch

from activetouch.search import BayesOpt, benchmark, optimise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--function", default="branin", help="a 2-D benchmark")
    parser.add_argument("--acquisitions", nargs="+", default=["ei"])
    parser.add_argument("--optimisers", nargs="+", default=["direct", "botorch"])
    parser.add_argument("--kernels", nargs="+", default=["se"], help="se, matern52, nn")
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting (seeds 0..)")
    parser.add_argument("--n-init", type=int, default=36)
    parser.add_argument("--trials", type=int, default=100)
    args = parser.parse_args()

    f = benchmark(args.function)
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"torch {torch.__version__} ({torch.get_num_threads()} threads; BayesOpt fits with 1), "
        f"{args.function}, {args.n_init} + {args.trials - args.n_init} trials\n"
    )
    columns = [
        "kernel",
        "acquisition",
        "maximiser",
        "wall s (median)",
        "wall s (min)",
        "CPU s (median)",
        "in ask s",
        "in tell + recommend s",
        "residual error (median)",
    ]
    print("| " + " | ".join(columns) + " |")
    print("|---" * len(columns) + "|")
    settings = [(k, a, o) for k in args.kernels for a in args.acquisitions for o in args.optimisers]
    for kernel, acquisition, optimiser in settings:
        walls, cpus, asks, tells, errors = [], [], [], [], []
        for seed in range(args.repeats):
            bo = BayesOpt(
                f.bounds,
                acquisition=acquisition,
                optimiser=optimiser,
                kernel=kernel,
                n_init=args.n_init,
                rng=seed,
            )
            start, cpu = time.perf_counter(), time.process_time()
            result = optimise(f, bo, trials=args.trials, seed=seed)
            walls.append(time.perf_counter() - start)
            cpus.append(time.process_time() - cpu)
            asks.append(result.timing[:, 0].sum())
            tells.append(result.timing[:, 2].sum())
            errors.append(f.residual_error(result.recommendation))
        cells = [kernel, acquisition, optimiser]
        cells += [f"{v:.1f}" for v in (np.median(walls), np.min(walls), np.median(cpus))]
        cells += [f"{np.median(asks):.1f}", f"{np.median(tells):.1f}"]
        cells.append(f"{np.median(errors):.4f}")
        print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
