"""What the commands share: option types, the task and rig options, and their checks."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from activetouch.errors import ActiveTouchError

RIG_OPTIONS = ("robot", "camera", "rig", "train", "time_scale")
#: Largest decision cost ``--c`` (a tap costing a million errors: the policy never taps).
MAX_C = 1e6
#: Defaults of the options that a resumed run takes from its directory instead.
LEARN_DEFAULTS = {
    "trials": 100,
    "init": 36,
    "samples": 1,
    "seed": 0,
    "c": 0.1,
    "weights": "0.001,0.001,0.001",
    "estimator": "histogram",
    "data_seed": 0,
}
#: Options a resumed run cannot take (its directory fixes them).
FIXED_BY_RESUME = (
    "task",
    "optimiser",
    "runs",
    "evaluate",
    "option",
    "out",
    "online",
    "threshold_min",
    "max_steps",
    *LEARN_DEFAULTS,
)


class CommandError(ActiveTouchError):
    """A user-facing error: printed as one line, exit status 2."""


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer in [low, high]; argparse names the option."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low or (high is not None and value > high):
            limit = f">= {low}" if high is None else f"in {low}..{high}"
            raise argparse.ArgumentTypeError(f"must be an integer {limit}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def grid(text: str) -> tuple[int, int]:
    try:
        t, f = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CommandError(f"a grid is TxF, e.g. 20x40; got {text!r}") from None
    if t < 2 or f < 2:
        raise CommandError(f"a grid needs at least 2 x 2 points, got {text!r}")
    return t, f


def grid_argument(text: str) -> tuple[int, int]:
    """An argparse type: a ``TxF`` grid of at least 2 x 2 points."""
    try:
        return grid(text)
    except CommandError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def positive(name: str, value: float, strictly: bool = True, high: float = math.inf) -> None:
    if not (value > 0 if strictly else value >= 0) or not value <= high:
        bound = "" if high == math.inf else f" and <= {high:g}"
        raise CommandError(f"{name} must be {'> 0' if strictly else '>= 0'}{bound}, got {value}")


class TaskChoices(tuple):
    """The registered task names, which also admit a user's ``module:DEFINITION``."""

    def __contains__(self, name: object) -> bool:
        from activetouch.tasks.registry import task_definition

        if tuple.__contains__(self, name):
            return True
        if not isinstance(name, str) or ":" not in name:
            return False
        try:
            task_definition(name)
        except ValueError as exc:
            print(f"activetouch: {exc}", file=sys.stderr)  # argparse then names the choices
            return False
        return True


def task_names(bench: bool = False) -> tuple[str, ...]:
    """The registered tasks (those with a rig bench only, if ``bench``)."""
    from activetouch.tasks.registry import task_definitions

    names = (d.name for d in task_definitions() if d.bench is not None or not bench)
    return TaskChoices(names)


def task_arguments(args: argparse.Namespace) -> dict:
    from activetouch.tasks.registry import task_definition

    definition = task_definition(args.task)
    arguments: dict = {"seed": args.data_seed}
    if definition.cost == "weights" and "c" in args.given:
        raise CommandError("--c is the perception tasks' decision cost; contour takes --weights")
    if definition.cost == "weights":
        try:
            a, b, g = (float(v) for v in args.weights.split(","))
        except ValueError:
            raise CommandError(
                f"--weights must be three numbers a,b,g, got {args.weights!r}"
            ) from None
        for name, v in zip("abg", (a, b, g), strict=True):
            positive(f"weight {name}", v, strictly=False)
        arguments["weights"] = (a, b, g)
    else:
        if "weights" in args.given:
            raise CommandError("--weights are the contour task's; use --c for this task")
        positive("--c", args.c, high=MAX_C)
        arguments["c"] = args.c
    if args.threshold_min is not None:
        if not 0.0 < args.threshold_min < 1.0:
            raise CommandError(f"--threshold-min must be in (0, 1), got {args.threshold_min}")
        high = definition.threshold_high
        arguments["threshold_bounds"] = (args.threshold_min, high)
    if args.estimator != "histogram":
        arguments["estimator"] = args.estimator
    if args.max_steps is not None:
        if args.max_steps < 1:
            raise CommandError(f"--max-steps must be >= 1, got {args.max_steps}")
        arguments["max_steps"] = args.max_steps
    return arguments


def parse_options(pairs: list[str]) -> dict:
    options = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise CommandError(f"--option needs KEY=VALUE, got {pair!r}")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    return options


def writable(directory: Path) -> Path:
    """Create an output directory, or say in one line why it cannot be."""
    from activetouch.experiments.run_directory import check_output_directory

    check_output_directory(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(
            f"cannot write to output directory {directory}: {exc.strerror}"
        ) from None
    return directory


def check_surface_size(grid: tuple[int, int], samples: int, option: str) -> None:
    """Refuse a brute-force surface too large to hold in memory, before building anything."""
    from activetouch.experiments.brute_force import MAX_SURFACE_EPISODES

    episodes = grid[0] * grid[1] * samples
    if episodes > MAX_SURFACE_EPISODES:
        raise CommandError(
            f"a {grid[0]} x {grid[1]} grid with {option} {samples} is {episodes:,} episodes; "
            f"at most {MAX_SURFACE_EPISODES:,} are run at once (reduce the grid or {option})"
        )


def quiet_opencv() -> None:
    """OpenCV's own ``[ WARN ]`` lines off: camera failures come as one-line errors instead."""
    with contextlib.suppress(ImportError, AttributeError):
        import cv2

        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)


def check_rig_arguments(args: argparse.Namespace, online: bool, resume: bool) -> None:
    """Rig options go with online runs; a resumed run keeps its rig file and training data."""
    given = [f"--{n.replace('_', '-')}" for n in RIG_OPTIONS if getattr(args, n) is not None]
    if not online:
        if given or args.online:
            raise CommandError(f"{', '.join(given) or '--online'}: only with an online run")
        return
    if args.workers > 1 or args.scheduler:
        raise CommandError("online episodes run on one rig, in this process: no --workers")
    if args.time_scale is not None:
        positive("--time-scale", args.time_scale)
    fixed = [g for g in given if g in ("--rig", "--train")]
    if resume and fixed:
        raise CommandError(f"{', '.join(fixed)}: fixed by the run being resumed")
    if not resume and args.train is None:
        raise CommandError("--online needs --train DATA.npz (taps from activetouch collect)")


@contextlib.contextmanager
def rig_errors(active: bool = True):
    """Camera and controller failures as one-line errors (the arm has gone back by then)."""
    if not active:
        yield
        return
    from activetouch.hardware import CameraError, RobotCommandError

    try:
        yield
    except (CameraError, RobotCommandError) as exc:
        raise CommandError(str(exc)) from None


def debug_options() -> argparse.ArgumentParser:
    """``--debug``, accepted after the command too."""
    options = argparse.ArgumentParser(add_help=False)
    options.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the full traceback of an error",
    )
    return options


def task_options() -> argparse.ArgumentParser:
    """The options that set up a task: its cost, threshold range, filter, data seed, steps."""
    options = argparse.ArgumentParser(add_help=False)
    options.add_argument(
        "--c",
        type=float,
        help="cost of one tap against one error (curvature, orientation; default 0.1)",
    )
    options.add_argument(
        "--weights",
        help="a,b,g weights of taps, active path and tracking error (contour; "
        "default 0.001,0.001,0.001)",
    )
    options.add_argument(
        "--threshold-min",
        type=float,
        help="lowest decision threshold searched (the dissertation uses 0.7 for orientation)",
    )
    options.add_argument(
        "--estimator",
        choices=("histogram", "particle"),
        help="the agent's Bayesian filter (default histogram)",
    )
    options.add_argument(
        "--data-seed", type=integer(0), help="seed of the simulated TacTip data (default 0)"
    )
    options.add_argument(
        "--max-steps", type=integer(1), help="taps after which an episode must decide (default 50)"
    )
    return options


def rig_options() -> argparse.ArgumentParser:
    """The options that name a rig: robot, camera, rig file, simulated time scale."""
    options = argparse.ArgumentParser(add_help=False)
    options.add_argument(
        "--robot", metavar="URL", help="abb://HOST:PORT, or sim for the simulated controller"
    )
    options.add_argument("--camera", metavar="SOURCE", help="camera index, video file, or sim")
    options.add_argument(
        "--rig",
        metavar="FILE",
        help="rig file: limits, frames, safe pose, camera, benches (--robot sim: built in)",
    )
    options.add_argument(
        "--time-scale",
        type=float,
        help="real seconds per simulated second of the simulated robot (default 1)",
    )
    return options


@dataclass(frozen=True)
class SharedOptions:
    """The parent parsers a command's parser takes its shared options from."""

    debug: argparse.ArgumentParser
    task: argparse.ArgumentParser
    rig: argparse.ArgumentParser

    @classmethod
    def build(cls) -> SharedOptions:
        """Fresh parent parsers (one set per :func:`~activetouch.cli.build_parser`)."""
        return cls(debug_options(), task_options(), rig_options())
