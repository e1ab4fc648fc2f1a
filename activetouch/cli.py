"""The ``activetouch`` command."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from activetouch import __version__
from activetouch.errors import ActiveTouchError
from activetouch.threads import limited_threads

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


def _integer(low: int, high: int | None = None) -> Callable[[str], int]:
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


def _grid_argument(text: str) -> tuple[int, int]:
    """An argparse type: a ``TxF`` grid of at least 2 x 2 points."""
    try:
        return _grid(text)
    except CommandError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _demo(args: argparse.Namespace) -> int:
    from activetouch.experiments.demo import run_demo

    run_demo(args.out, seed=args.seed, progress=not args.no_progress)
    return 0


def _positive(name: str, value: float, strictly: bool = True, high: float = math.inf) -> None:
    if not (value > 0 if strictly else value >= 0) or not value <= high:
        bound = "" if high == math.inf else f" and <= {high:g}"
        raise CommandError(f"{name} must be {'> 0' if strictly else '>= 0'}{bound}, got {value}")


class _TaskChoices(tuple):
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


def _task_names(bench: bool = False) -> tuple[str, ...]:
    """The registered tasks (those with a rig bench only, if ``bench``)."""
    from activetouch.tasks.registry import task_definitions

    names = (d.name for d in task_definitions() if d.bench is not None or not bench)
    return _TaskChoices(names)


def _task_arguments(args: argparse.Namespace) -> dict:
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
            _positive(f"weight {name}", v, strictly=False)
        arguments["weights"] = (a, b, g)
    else:
        if "weights" in args.given:
            raise CommandError("--weights are the contour task's; use --c for this task")
        _positive("--c", args.c, high=MAX_C)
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


def _options(pairs: list[str]) -> dict:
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


def _executor(args: argparse.Namespace):
    """The executor of ``--scheduler`` or ``--workers``, and how to stop it (normally, at once)."""
    if args.scheduler:
        try:
            from dask.distributed import Client
        except ImportError:  # an optional dependency, for this flag only
            raise CommandError(
                "--scheduler needs Dask, which is not installed: pip install 'activetouch[cluster]'"
            ) from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except OSError as exc:
            raise CommandError(
                f"cannot reach the Dask scheduler at {args.scheduler}: {exc}"
            ) from exc
        return client.get_executor(), client.close, client.close
    if args.workers > 1:
        from activetouch.search.worker_pool import WorkerPool

        pool = WorkerPool(args.workers)
        return pool, pool.shutdown, pool.terminate
    return None, lambda: None, lambda: None


def _writable(directory: Path) -> Path:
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


def _resumed_run(args: argparse.Namespace) -> tuple:
    """The task, optimiser and settings of ``--resume DIR``, all from its config.json."""
    from activetouch.experiments.run_directory import load_config
    from activetouch.experiments.task_spec import TaskSpec

    given = [f"--{n.replace('_', '-')}" for n in FIXED_BY_RESUME if n in args.given]
    if given:
        raise CommandError(
            f"{', '.join(given)}: fixed by the run being resumed (its config.json); "
            "give --resume DIR alone, or start a new run with --out"
        )
    config = load_config(args.resume)
    spec = TaskSpec(config["task"], config["task_arguments"])
    kwargs = {k: config[k] for k in ("trials", "init", "samples", "runs", "seed", "evaluate")}
    _check_rig_arguments(args, online="online" in spec.arguments, resume=True)
    print(f"resuming {config['optimiser']} on {config['task']} in {args.resume}", file=sys.stderr)
    return args.resume, spec, config["optimiser"], config["options"], kwargs


def _new_run(args: argparse.Namespace) -> tuple:
    """The task, optimiser and settings of a new run, checked (nothing is written here)."""
    from activetouch.experiments.run_directory import check_output_directory
    from activetouch.experiments.task_spec import TaskSpec
    from activetouch.search.registry import check_optimiser_name

    if args.task is None or args.optimiser is None:
        raise CommandError("give TASK and --optimiser, or --resume DIR")
    check_optimiser_name(args.optimiser)
    bayesian = args.optimiser.startswith("bayes")
    if "init" in args.given and not bayesian:
        raise CommandError(
            f"--init is the initial design of Bayesian optimisation; {args.optimiser} has none"
        )
    _check_rig_arguments(args, online=args.online, resume=False)
    if args.runs is None:
        args.runs = 1 if args.online else 10
    if bayesian and args.trials < args.init:
        raise CommandError(f"--trials ({args.trials}) must be at least --init ({args.init})")
    out = check_output_directory(args.out or Path("runs") / f"{args.task}-{args.optimiser}")
    arguments = _task_arguments(args)
    evaluate = args.evaluate
    if args.online:
        from activetouch.experiments.online import ONLINE_EVALUATE, online_arguments

        arguments["online"] = online_arguments(args.task, args.rig, args.robot, args.train)
        evaluate = ONLINE_EVALUATE if evaluate is None else evaluate
    kwargs = {
        "trials": args.trials,
        "init": args.init,
        "samples": args.samples,
        "runs": args.runs,
        "seed": args.seed,
        "evaluate": evaluate,
    }
    return out, TaskSpec(args.task, arguments), args.optimiser, _options(args.option), kwargs


def _learn(args: argparse.Namespace) -> int:
    from activetouch.experiments.learning import learn

    if args.resume is not None:
        out, spec, optimiser, options, kwargs = _resumed_run(args)
    else:
        out, spec, optimiser, options, kwargs = _new_run(args)
    online = "online" in spec.arguments
    if online and args.brute_force:
        raise CommandError("--brute-force needs offline data; it is not run online")
    if args.brute_force:
        _check_surface_size(args.brute_force, args.bf_samples, "--bf-samples")
    executor, close, stop = _executor(args)
    results: list = []
    session = contextlib.nullcontext(spec)
    if online:
        from activetouch.experiments.online import online_session

        _quiet_opencv()
        _writable(out)  # the session records its devices there before learn() takes it
        session = online_session(
            spec.name, spec.arguments, out, args.robot, args.camera, args.time_scale
        )
    try:
        with _rig_errors(online), session as spec:
            summary = learn(
                spec,
                optimiser,
                out,
                executor=executor,
                options=options,
                progress=not args.no_progress,
                results=results,
                **kwargs,
            )
    except KeyboardInterrupt:
        stop()
        if (out / "config.json").is_file():
            print(f"stopped; continue with: activetouch learn --resume {out}", file=sys.stderr)
        raise
    except BaseException:
        stop()
        raise
    close()
    _learn_outputs(args, spec, optimiser, out, summary, results, kwargs["seed"])
    return 0


def _learn_outputs(
    args: argparse.Namespace,
    spec,
    optimiser: str,
    out: Path,
    summary,
    results: list,
    seed: int,
) -> None:
    """Brute force (if asked), plots and the table of a finished ``learn``."""
    from activetouch.experiments import plots
    from activetouch.experiments.brute_force import brute_force_optimum
    from activetouch.experiments.progress import working
    from activetouch.experiments.run_directory import write_atomically

    task = spec.task
    names = list(task.param_names)
    optimum = None
    if args.brute_force:
        t, f = args.brute_force
        lo, hi = task.param_bounds
        with working(f"brute force ({t} x {f} x {args.bf_samples} episodes)", not args.no_progress):
            optimum = brute_force_optimum(
                task,
                (np.linspace(lo[0], hi[0], t), np.linspace(lo[1], hi[1], f)),
                args.bf_samples,
                np.random.default_rng(np.random.SeedSequence([seed, 7])),
            )
        write_atomically(out / "brute_force.json", json.dumps(optimum.to_dict()))
    for i, result in enumerate(results):
        plots.convergence(
            result,
            names,
            out / f"run-{i:02d}-convergence.png",
            title=f"{optimiser} on {spec.name}, run {i}",
        )
    plots.run_boxes(
        {optimiser: summary}, out / "runs.png", optimum, title=f"{spec.name}: {optimiser}"
    )
    if results and optimiser.startswith("bayes"):
        lo, hi = task.param_bounds
        plots.response_surface(
            results[0].optimiser,
            (np.linspace(lo[0], hi[0], 40), np.linspace(lo[1], hi[1], 40)),
            out / "response-surface.png",
            names=tuple(names),
            title=f"{optimiser} on {spec.name}: GP posterior mean, run 0",
        )
    print(
        f"{'run':>4}  "
        + "".join(f"{n:>14}" for n in names)
        + f"{'return':>10}{'se':>8}{'trials':>8}"
    )
    for r in summary.runs:
        print(
            f"{r.run:>4}  "
            + "".join(f"{v:>14.3f}" for v in r.recommendation)
            + f"{r.estimated_return:>10.3f}{r.estimated_se:>8.3f}{r.trials:>8}"
        )
    if optimum is not None:
        within = int(optimum.within(summary.returns()).sum())
        print(
            f"brute-force optimum {optimum.theta.round(3).tolist()} return {optimum.value:.3f}; "
            f"{within} of {len(summary.runs)} runs within 5%"
        )
    print(f"wrote {out / 'summary.json'} and plots", file=sys.stderr)


def _check_surface_size(grid: tuple[int, int], samples: int, option: str) -> None:
    """Refuse a brute-force surface too large to hold in memory, before building anything."""
    from activetouch.experiments.brute_force import MAX_SURFACE_EPISODES

    episodes = grid[0] * grid[1] * samples
    if episodes > MAX_SURFACE_EPISODES:
        raise CommandError(
            f"a {grid[0]} x {grid[1]} grid with {option} {samples} is {episodes:,} episodes; "
            f"at most {MAX_SURFACE_EPISODES:,} are run at once (reduce the grid or {option})"
        )


def _quiet_opencv() -> None:
    """OpenCV's own ``[ WARN ]`` lines off: camera failures come as one-line errors instead."""
    with contextlib.suppress(ImportError, AttributeError):
        import cv2

        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)


def _check_rig_arguments(args: argparse.Namespace, online: bool, resume: bool) -> None:
    """Rig options go with online runs; a resumed run keeps its rig file and training data."""
    given = [f"--{n.replace('_', '-')}" for n in RIG_OPTIONS if getattr(args, n) is not None]
    if not online:
        if given or args.online:
            raise CommandError(f"{', '.join(given) or '--online'}: only with an online run")
        return
    if args.workers > 1 or args.scheduler:
        raise CommandError("online episodes run on one rig, in this process: no --workers")
    if args.time_scale is not None:
        _positive("--time-scale", args.time_scale)
    fixed = [g for g in given if g in ("--rig", "--train")]
    if resume and fixed:
        raise CommandError(f"{', '.join(fixed)}: fixed by the run being resumed")
    if not resume and args.train is None:
        raise CommandError("--online needs --train DATA.npz (taps from activetouch collect)")


@contextlib.contextmanager
def _rig_errors(active: bool = True):
    """Camera and controller failures as one-line errors (the arm has gone back by then)."""
    if not active:
        yield
        return
    from activetouch.hardware import CameraError, RobotCommandError

    try:
        yield
    except (CameraError, RobotCommandError) as exc:
        raise CommandError(str(exc)) from None


def _collect(args: argparse.Namespace) -> int:
    from activetouch.experiments.collection import collect_dataset, parse_values
    from activetouch.experiments.rig_setup import rig_config

    if args.time_scale is not None:
        _positive("--time-scale", args.time_scale)
    config = rig_config(args.rig, args.robot)
    _quiet_opencv()
    with _rig_errors():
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


def _grid(text: str) -> tuple[int, int]:
    try:
        t, f = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CommandError(f"a grid is TxF, e.g. 20x40; got {text!r}") from None
    if t < 2 or f < 2:
        raise CommandError(f"a grid needs at least 2 x 2 points, got {text!r}")
    return t, f


def _surface(args: argparse.Namespace) -> int:
    from activetouch.experiments import plots
    from activetouch.experiments.brute_force import brute_force_optimum
    from activetouch.experiments.progress import working
    from activetouch.experiments.run_directory import write_atomically
    from activetouch.experiments.task_spec import TaskSpec

    t, f = args.grid
    _check_surface_size(args.grid, args.samples, "--samples")
    out = _writable(args.out or Path("runs") / f"{args.task}-surface")
    spec = TaskSpec(args.task, _task_arguments(args))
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
    write_atomically(
        out / "brute_force.json",
        json.dumps({**bf.to_dict(), "task": repr(task), "seconds": seconds}),
    )
    names = tuple(task.param_names)
    plots.surface(
        bf.grid,
        bf.mean,
        out / "surface.png",
        names=names,
        mark=bf.theta,
        optimum_value=bf.value,
        title=f"{spec.name}: mean return over {args.samples} episodes",
    )
    from activetouch.tasks.perception import FocalPerceptionTask

    if args.noise and isinstance(task, FocalPerceptionTask):
        plots.noise_levels(
            task, float(bf.theta[0]), np.linspace(lo[1], hi[1], 81), out / "noise-levels.png", rng
        )
    print(
        f"{t} x {f} x {args.samples} surface in {seconds:.1f} s; best {names[0]} "
        f"{bf.theta[0]:.3f}, {names[1]} {bf.theta[1]:.2f}: return {bf.value:.4f} "
        f"(+- {bf.value_se:.4f}, fresh episodes); worst cell {bf.mean.min():.3f}"
    )
    print(f"wrote {out}/surface.png and brute_force.json", file=sys.stderr)
    return 0


def _sim_abb(args: argparse.Namespace) -> int:
    from activetouch.hardware.sim import SimulatedAbbController

    controller = SimulatedAbbController(args.host, args.port, time_scale=args.time_scale)
    try:
        controller.start()
    except OSError as exc:
        raise CommandError(f"cannot listen on {args.host}:{args.port}: {exc}") from exc
    host, port = controller.address
    # announced inside the try: a Ctrl-C right after the announcement is a clean stop too
    try:
        print(
            f"simulated ABB controller listening on {host}:{port} "
            f"(time scale {args.time_scale:g}); Ctrl-C stops it",
            flush=True,
        )
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("simulated ABB controller stopped", flush=True)
    finally:
        controller.stop()


def _benchmark(args: argparse.Namespace) -> int:
    from activetouch.search.study import (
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
        _writable(args.out)
        checkpoint = args.out / "appendix_a_runs.jsonl"
    results = run_study(cases, args.runs, budget, args.jobs, report, args.bo_runs, checkpoint)
    print(tables_markdown(summarise(results)))
    if args.out is not None:
        paths = save(results, args.out)
        print("wrote " + ", ".join(str(p) for p in paths.values()), file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="activetouch",
        description=(
            "Goal-based learning of active tactile perception policies "
            "(Bayesian filters + parameterised policies + direct policy search)."
        ),
    )
    parser.add_argument("--version", action="version", version=f"activetouch {__version__}")
    debug = argparse.ArgumentParser(add_help=False)
    debug.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the full traceback of an error",
    )
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        parents=[debug],
        help="the main job: learn the curvature policy with BO-UCB and compare with brute force",
        description=(
            "Build (or load cached) simulated curvature data, find the brute-force optimum of "
            "the active focal policy at c = 0.1, learn it with Bayesian optimisation (UCB, "
            "36 + 64 trials), and print how close the learned policy comes (on 20,000 fresh "
            "episodes) and whether it is within 5% of the optimum."
        ),
    )
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="where plots go")
    demo.add_argument("--seed", type=_integer(0), default=0, help="random seed")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(handler=_demo)

    task_options = argparse.ArgumentParser(add_help=False)
    task_options.add_argument(
        "--c",
        type=float,
        help="cost of one tap against one error (curvature, orientation; default 0.1)",
    )
    task_options.add_argument(
        "--weights",
        help="a,b,g weights of taps, active path and tracking error (contour; "
        "default 0.001,0.001,0.001)",
    )
    task_options.add_argument(
        "--threshold-min",
        type=float,
        help="lowest decision threshold searched (the dissertation uses 0.7 for orientation)",
    )
    task_options.add_argument(
        "--estimator",
        choices=("histogram", "particle"),
        help="the agent's Bayesian filter (default histogram)",
    )
    task_options.add_argument(
        "--data-seed", type=_integer(0), help="seed of the simulated TacTip data (default 0)"
    )
    task_options.add_argument(
        "--max-steps", type=_integer(1), help="taps after which an episode must decide (default 50)"
    )

    rig_options = argparse.ArgumentParser(add_help=False)
    rig_options.add_argument(
        "--robot", metavar="URL", help="abb://HOST:PORT, or sim for the simulated controller"
    )
    rig_options.add_argument("--camera", metavar="SOURCE", help="camera index, video file, or sim")
    rig_options.add_argument(
        "--rig",
        metavar="FILE",
        help="rig file: limits, frames, safe pose, camera, benches (--robot sim: built in)",
    )
    rig_options.add_argument(
        "--time-scale",
        type=float,
        help="real seconds per simulated second of the simulated robot (default 1)",
    )

    collect = sub.add_parser(
        "collect",
        parents=[rig_options, debug],
        help="collect a task's taps on a rig into a dataset (resumable)",
        description=(
            "Run a task's tap protocol on a rig and save the taps as a .npz dataset. Each tap "
            "is kept as soon as it is made; after Ctrl-C or a crash the same command continues. "
            "The arm returns to its safe pose on exit."
        ),
    )
    collect.add_argument("task", choices=_task_names(bench=True), help="whose protocol")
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
    collect.set_defaults(handler=_collect)

    learn = sub.add_parser(
        "learn",
        parents=[task_options, rig_options, debug],
        help="learn a policy's parameters by direct policy search",
        description=(
            "Run direct policy search on a task (curvature, orientation or contour) with any "
            "optimiser, --runs times. Writes one trial log per run, summary.json (each run's "
            "recommended parameters and their return estimated on fresh episodes) and plots to "
            "--out. A killed run continues with --resume DIR (alone: the directory's "
            "config.json fixes the task, optimiser and settings); one process at a time may "
            "run in a directory. With --online, every episode "
            "runs on a rig (--robot, --camera, --rig), the agent fitted on --train taps."
        ),
    )
    learn.add_argument("task", nargs="?", choices=_task_names(), help="the learning problem")
    learn.add_argument(
        "--optimiser",
        help="a registered optimiser (e.g. bayes-ucb, bayes-ei, xnes, snes, cmaes) or module:Class",
    )
    learn.add_argument(
        "--trials", type=_integer(1), help="trials per run (BO: incl. --init; default 100)"
    )
    learn.add_argument(
        "--init", type=_integer(2), help="initial design of BO only (default 6 x 6 = 36)"
    )
    learn.add_argument(
        "--samples", type=_integer(1), help="episodes averaged per trial (default 1)"
    )
    learn.add_argument("--runs", type=_integer(1), help="independent runs (10; 1 with --online)")
    learn.add_argument("--seed", type=_integer(0), help="seed of everything (default 0)")
    learn.add_argument(
        "--evaluate",
        type=_integer(1),
        help="fresh episodes per recommendation (20000 or 100; 10 online)",
    )
    learn.add_argument("--online", action="store_true", help="run the episodes on a rig")
    learn.add_argument("--train", type=Path, help="training taps of an online run (.npz)")
    learn.add_argument(
        "--option",
        action="append",
        metavar="KEY=VALUE",
        help="optimiser option, e.g. kappa=2.5 (repeatable)",
    )
    parallel = learn.add_mutually_exclusive_group()
    parallel.add_argument(
        "--workers", type=_integer(1), default=1, help="local worker processes (runs in parallel)"
    )
    parallel.add_argument(
        "--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://127.0.0.1:8786"
    )
    learn.add_argument("--out", type=Path, help="output directory (default runs/TASK-OPTIMISER)")
    learn.add_argument("--resume", type=Path, metavar="DIR", help="continue an interrupted run")
    learn.add_argument(
        "--brute-force",
        metavar="TxF",
        type=_grid_argument,
        help="also compute the brute-force optimum on a TxF grid, for the plots",
    )
    learn.add_argument(
        "--bf-samples", type=_integer(1), default=200, help="episodes per brute-force cell"
    )
    learn.add_argument("--no-progress", action="store_true", help="no progress bars")
    learn.set_defaults(handler=_learn)

    surface = sub.add_parser(
        "surface",
        parents=[task_options, debug],
        help="the brute-force objective surface of a task",
        description="Mean return over a grid of policy parameters (figures 4.2 and 4.13).",
    )
    surface.add_argument("task", choices=_task_names(), help="the learning problem")
    surface.add_argument(
        "--grid",
        type=_grid_argument,
        default=(20, 40),
        help="grid size TxF, thresholds x second parameter (default 20x40)",
    )
    surface.add_argument("--samples", type=_integer(1), default=100, help="episodes per grid point")
    surface.add_argument(
        "--refine", type=_integer(1), default=8, help="best cells re-evaluated afresh"
    )
    surface.add_argument(
        "--noise",
        action="store_true",
        help="also plot returns averaged over 1/10/100 episodes (figure 4.4)",
    )
    surface.add_argument("--seed", type=_integer(0), default=0, help="random seed")
    surface.add_argument("--out", type=Path, help="output directory (default runs/TASK-surface)")
    surface.add_argument("--no-progress", action="store_true", help="no progress display")
    surface.set_defaults(handler=_surface)

    sim_abb = sub.add_parser(
        "sim-abb",
        parents=[debug],
        help="serve a simulated ABB controller (RAPID socket protocol) until Ctrl-C",
    )
    sim_abb.add_argument(
        "--port", type=_integer(0, 65535), default=5000, help="port (0 picks a free one)"
    )
    sim_abb.add_argument("--host", default="127.0.0.1", help="address to bind (loopback)")
    sim_abb.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="real seconds per simulated second of motion (0: instant moves)",
    )
    sim_abb.set_defaults(handler=_sim_abb)

    bench = sub.add_parser(
        "benchmark",
        parents=[debug],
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
    bench.set_defaults(handler=_benchmark)
    return parser


@limited_threads(1)  # results do not depend on OPENBLAS_NUM_THREADS; fastest here
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``activetouch`` command; returns the exit status.

    The project's own errors (:class:`~activetouch.errors.ActiveTouchError`)
    and operating-system errors are printed as one line (exit status 2);
    anything else is a bug and keeps its traceback. ``--debug`` shows the
    traceback of every error.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    _note_given_options(args)
    start = time.perf_counter()
    try:
        with _one_line_warnings(args.command):
            status = args.handler(args)
    except (ActiveTouchError, OSError) as exc:
        if args.debug:
            raise
        print(f"activetouch {args.command}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"activetouch {args.command}: interrupted", file=sys.stderr)
        return 130
    if args.command in ("demo", "learn", "surface", "collect"):
        print(f"finished in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return status


def _note_given_options(args: argparse.Namespace) -> None:
    """Record which learning options were given (``args.given``), then fill their defaults."""
    args.given = {n for n in FIXED_BY_RESUME if getattr(args, n, None) not in (None, False)}
    for name, value in LEARN_DEFAULTS.items():
        if hasattr(args, name) and getattr(args, name) is None:
            setattr(args, name, value)


def _message(exc: BaseException) -> str:
    """One line: an OS error by its file and reason, not its ``[Errno N]`` form."""
    if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, ActiveTouchError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror}"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


@contextlib.contextmanager
def _one_line_warnings(command: str) -> Iterator[None]:
    """Library warnings as ``activetouch CMD: warning: ...``, without a source line."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"activetouch {command}: warning: {message}", file=file or sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


if __name__ == "__main__":
    sys.exit(main())
