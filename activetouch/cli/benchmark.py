"""``activetouch benchmark``: the optimisers on the appendix A benchmarks."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from activetouch.cli.arguments import CommandError, SharedOptions, writable


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``benchmark``."""
    bench = sub.add_parser(
        "benchmark",
        parents=[shared.debug],
        help="compare the optimisers on the appendix A benchmarks (tables A.2-A.6)",
        description=(
            "Run every optimiser on the paraboloid, Branin-Hoo and Ackley benchmarks (and the "
            "paraboloid with noise) and print tables A.2-A.6 as Markdown."
        ),
    )
    bench.add_argument("--runs", type=int, default=10, help="runs per case (seeds 0..runs-1)")
    bench.add_argument("--bo-runs", type=int, help="runs per Bayesian case (default: --runs)")
    bench.add_argument(
        "--optimisers", nargs="+", metavar="NAME", help="registry names (default: all)"
    )
    bench.add_argument(
        "--functions",
        nargs="+",
        choices=("paraboloid", "branin", "ackley"),
        help="benchmarks (default: all three)",
    )
    bench.add_argument(
        "--noise", nargs="*", type=float, metavar="SD", help="noise sds on the paraboloid"
    )
    bench.add_argument("--trials", type=int, default=500, help="trials of stochastic optimisers")
    bench.add_argument("--bo-init", type=int, default=16, help="initial design of BO")
    bench.add_argument("--bo-trials", type=int, default=100, help="BO trials after the design")
    bench.add_argument("--jobs", type=int, default=1, help="parallel processes")
    bench.add_argument(
        "--out",
        type=Path,
        help="write JSON, CSV, tables and plot here; finished runs are kept in "
        "appendix_a_runs.jsonl there, so a rerun continues an interrupted study",
    )
    bench.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch benchmark``; returns the exit status."""
    from activetouch.experiments.study import (
        BAYESIAN,
        FUNCTIONS,
        NOISE_LEVELS,
        STOCHASTIC,
        Budget,
        default_cases,
        run_study,
        save,
        summarise,
        tables_markdown,
    )

    for name, value, minimum in (
        ("--runs", args.runs, 1),
        ("--bo-runs", args.runs if args.bo_runs is None else args.bo_runs, 1),
        ("--trials", args.trials, 1),
        ("--bo-init", args.bo_init, 2),
        ("--bo-trials", args.bo_trials, 1),
        ("--jobs", args.jobs, 1),
    ):
        if value < minimum:
            raise CommandError(f"{name} must be at least {minimum}, got {value}")
    cases = default_cases(
        args.optimisers or STOCHASTIC + BAYESIAN,
        args.functions or FUNCTIONS,
        NOISE_LEVELS if args.noise is None else args.noise,
    )
    budget = Budget(args.trials, args.bo_init, args.bo_trials)
    print(
        f"{len(cases)} cases x {args.runs} runs ({args.bo_runs or args.runs} Bayesian) on "
        f"{args.jobs} process(es); {budget.stochastic} "
        f"trials (stochastic), {budget.bo_init} + {budget.bo_trials} (Bayesian)",
        file=sys.stderr,
    )

    def report(result: dict, done: int, total: int) -> None:
        c = result["case"]
        print(
            f"[{done}/{total}] {c['optimiser']} on {c['function']} (noise {c['noise']:g}) "
            f"run {result['run']}: residual error {result['residual_error']:.3g} "
            f"in {result['seconds']:.1f} s",
            file=sys.stderr,
            flush=True,
        )

    checkpoint = None
    if args.out is not None:
        writable(args.out)
        checkpoint = args.out / "appendix_a_runs.jsonl"
    results = run_study(cases, args.runs, budget, args.jobs, report, args.bo_runs, checkpoint)
    print(tables_markdown(summarise(results)))
    if args.out is not None:
        paths = save(results, args.out)
        print("wrote " + ", ".join(str(p) for p in paths.values()), file=sys.stderr)
    return 0
