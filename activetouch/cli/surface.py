"""``activetouch surface``: the brute-force objective surface of a task."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from activetouch.cli.arguments import (
    CommandError,
    SharedOptions,
    check_surface_size,
    grid_argument,
    integer,
    task_arguments,
    task_names,
    writable,
)


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``surface``."""
    surface = sub.add_parser(
        "surface",
        parents=[shared.task, shared.debug],
        help="the brute-force objective surface of a task",
        description="Mean return over a grid of policy parameters (figures 4.2 and 4.13).",
    )
    surface.add_argument("task", choices=task_names(), help="the learning problem")
    surface.add_argument(
        "--grid",
        type=grid_argument,
        default=(20, 40),
        help="grid size TxF, thresholds x second parameter (default 20x40)",
    )
    surface.add_argument("--samples", type=integer(1), default=100, help="episodes per grid point")
    surface.add_argument(
        "--refine", type=integer(1), default=8, help="best cells re-evaluated afresh"
    )
    surface.add_argument(
        "--noise",
        action="store_true",
        help="also plot returns averaged over 1/10/100 episodes (figure 4.4)",
    )
    surface.add_argument("--seed", type=integer(0), default=0, help="random seed")
    surface.add_argument("--out", type=Path, help="output directory (default runs/TASK-surface)")
    surface.add_argument("--no-progress", action="store_true", help="no progress display")
    surface.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch surface``; returns the exit status."""
    from activetouch.experiments.brute_force import brute_force_optimum
    from activetouch.experiments.progress import working
    from activetouch.experiments.reporting import report_surface
    from activetouch.experiments.task_spec import TaskSpec

    t, f = args.grid
    check_surface_size(args.grid, args.samples, "--samples")
    out = writable(args.out or Path("runs") / f"{args.task}-surface")
    spec = TaskSpec(args.task, task_arguments(args))
    try:
        task = spec.task
    except (ValueError, TypeError) as exc:  # the task's own checks of its arguments
        raise CommandError(f"task {spec.name}: {exc}") from None
    lo, hi = task.param_bounds
    grid = (np.linspace(lo[0], hi[0], t), np.linspace(lo[1], hi[1], f))
    rng = np.random.default_rng(args.seed)
    start = time.perf_counter()
    with working(f"surface ({t} x {f} x {args.samples} episodes)", not args.no_progress):
        bf = brute_force_optimum(task, grid, args.samples, rng, refine=args.refine)
    seconds = time.perf_counter() - start
    report_surface(spec, bf, out, seconds, args.noise, rng)
    return 0
