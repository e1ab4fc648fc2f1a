"""``activetouch demo``: the main job, end to end."""

from __future__ import annotations

import argparse
from pathlib import Path

from activetouch.cli.arguments import SharedOptions, integer


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``demo``."""
    demo = sub.add_parser(
        "demo",
        parents=[shared.debug],
        help="the main job: learn the curvature policy with BO-UCB and compare with brute force",
        description=(
            "Build (or load cached) simulated curvature data, find the brute-force optimum of "
            "the active focal policy at c = 0.1, learn it with Bayesian optimisation (UCB, "
            "36 + 64 trials), and print how close the learned policy comes (on 20,000 fresh "
            "episodes) and whether it is within 5% of the optimum."
        ),
    )
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="where plots go")
    demo.add_argument("--seed", type=integer(0), default=0, help="random seed")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch demo``; returns the exit status."""
    from activetouch.experiments.demo import run_demo

    run_demo(args.out, seed=args.seed, progress=not args.no_progress)
    return 0
