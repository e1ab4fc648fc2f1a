"""``activetouch collect``: a task's tap protocol on a rig, into a dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from activetouch.cli.arguments import SharedOptions, positive, quiet_opencv, rig_errors, task_names


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``collect``."""
    collect = sub.add_parser(
        "collect",
        parents=[shared.rig, shared.debug],
        help="collect a task's taps on a rig into a dataset (resumable)",
        description=(
            "Run a task's tap protocol on a rig and save the taps as a .npz dataset. Each tap "
            "is kept as soon as it is made; after Ctrl-C or a crash the same command continues. "
            "The arm returns to its safe pose on exit."
        ),
    )
    collect.add_argument("task", choices=task_names(bench=True), help="whose protocol")
    collect.add_argument("--out", type=Path, required=True, help="the dataset to write (.npz)")
    collect.add_argument(
        "--positions",
        metavar="LIST",
        help="tap positions, mm: a,b,c or start:stop:step, e.g. --positions=-22:-18:0.4",
    )
    collect.add_argument(
        "--classes", metavar="LIST", help="object ids (curvature) or edge angles, deg (orientation)"
    )
    collect.add_argument(
        "--part",
        choices=("train", "test"),
        default="train",
        help="what the taps are for (in the metadata; seeds the simulated tip's noise)",
    )
    collect.add_argument("--no-progress", action="store_true", help="no progress bar")
    collect.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch collect``; returns the exit status."""
    from activetouch.experiments.collection import collect_dataset, parse_values
    from activetouch.experiments.rig_setup import rig_config

    if args.time_scale is not None:
        positive("--time-scale", args.time_scale)
    config = rig_config(args.rig, args.robot)
    quiet_opencv()
    with rig_errors():
        dataset = collect_dataset(
            args.task,
            config,
            args.out,
            args.robot,
            args.camera,
            positions=parse_values(args.positions),
            classes=parse_values(args.classes),
            part=args.part,
            time_scale=1.0 if args.time_scale is None else args.time_scale,
            progress=not args.no_progress,
        )
    lost = [n for n in dataset.metadata["lost_pins"] if n]
    print(
        f"{len(dataset)} taps of {dataset.frames} frames x {dataset.pins} pins; "
        f"{len(lost)} taps lost pins; wrote {args.out}"
    )
    return 0
