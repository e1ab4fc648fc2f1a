"""``activetouch learn``: direct policy search on a task, offline or on a rig."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from activetouch.cli.arguments import (
    FIXED_BY_RESUME,
    CommandError,
    SharedOptions,
    check_rig_arguments,
    check_surface_size,
    grid_argument,
    integer,
    parse_options,
    quiet_opencv,
    rig_errors,
    task_arguments,
    task_names,
    writable,
)


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``learn``."""
    learn = sub.add_parser(
        "learn",
        parents=[shared.task, shared.rig, shared.debug],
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
    learn.add_argument("task", nargs="?", choices=task_names(), help="the learning problem")
    learn.add_argument(
        "--optimiser",
        help="a registered optimiser (e.g. bayes-ucb, bayes-ei, xnes, snes, cmaes) or module:Class",
    )
    learn.add_argument(
        "--trials", type=integer(1), help="trials per run (BO: incl. --init; default 100)"
    )
    learn.add_argument(
        "--init", type=integer(2), help="initial design of BO only (default 6 x 6 = 36)"
    )
    learn.add_argument("--samples", type=integer(1), help="episodes averaged per trial (default 1)")
    learn.add_argument("--runs", type=integer(1), help="independent runs (10; 1 with --online)")
    learn.add_argument("--seed", type=integer(0), help="seed of everything (default 0)")
    learn.add_argument(
        "--evaluate",
        type=integer(1),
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
        "--workers", type=integer(1), default=1, help="local worker processes (runs in parallel)"
    )
    parallel.add_argument(
        "--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://127.0.0.1:8786"
    )
    learn.add_argument("--out", type=Path, help="output directory (default runs/TASK-OPTIMISER)")
    learn.add_argument("--resume", type=Path, metavar="DIR", help="continue an interrupted run")
    learn.add_argument(
        "--brute-force",
        metavar="TxF",
        type=grid_argument,
        help="also compute the brute-force optimum on a TxF grid, for the plots",
    )
    learn.add_argument(
        "--bf-samples", type=integer(1), default=200, help="episodes per brute-force cell"
    )
    learn.add_argument("--no-progress", action="store_true", help="no progress bars")
    learn.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch learn`` (a new run or ``--resume``); returns the exit status."""
    from activetouch.experiments.learning import learn
    from activetouch.experiments.reporting import report_learning

    if args.resume is not None:
        out, spec, optimiser, options, kwargs = _resumed_run(args)
    else:
        out, spec, optimiser, options, kwargs = _new_run(args)
    online = "online" in spec.arguments
    if online and args.brute_force:
        raise CommandError("--brute-force needs offline data; it is not run online")
    if args.brute_force:
        check_surface_size(args.brute_force, args.bf_samples, "--bf-samples")
    executor, close, stop = _executor(args)
    results: list = []
    session = contextlib.nullcontext(spec)
    if online:
        from activetouch.experiments.online import online_session

        quiet_opencv()
        writable(out)  # the session records its devices there before learn() takes it
        session = online_session(
            spec.name, spec.arguments, out, args.robot, args.camera, args.time_scale
        )
    try:
        with rig_errors(online), session as spec:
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
    report_learning(
        spec,
        optimiser,
        out,
        summary,
        results,
        kwargs["seed"],
        args.brute_force,
        args.bf_samples,
        progress=not args.no_progress,
    )
    return 0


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
    check_rig_arguments(args, online="online" in spec.arguments, resume=True)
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
    check_rig_arguments(args, online=args.online, resume=False)
    if args.runs is None:
        args.runs = 1 if args.online else 10
    if bayesian and args.trials < args.init:
        raise CommandError(f"--trials ({args.trials}) must be at least --init ({args.init})")
    out = check_output_directory(args.out or Path("runs") / f"{args.task}-{args.optimiser}")
    arguments = task_arguments(args)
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
    return out, TaskSpec(args.task, arguments), args.optimiser, parse_options(args.option), kwargs
