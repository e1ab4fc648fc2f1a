"""The ``activetouch`` command."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

RIG_OPTIONS = ("robot", "camera", "rig", "train", "time_scale")


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def _demo(args: argparse.Namespace) -> int:
    from activetouch.experiments.demo import run_demo

    run_demo(args.out, seed=args.seed, progress=not args.no_progress)
    return 0


def _positive(name: str, value: float, strictly: bool = True) -> None:
    if not (value > 0 if strictly else value >= 0):
        raise CommandError(f"{name} must be {'> 0' if strictly else '>= 0'}, got {value}")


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
        _positive("--c", args.c)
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
    if args.scheduler:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - dask is a dependency
            raise CommandError(f"--scheduler needs dask.distributed: {exc}") from exc
        try:
            client = Client(args.scheduler, timeout="10s")
        except OSError as exc:
            raise CommandError(
                f"cannot reach the Dask scheduler at {args.scheduler}: {exc}"
            ) from exc
        return client.get_executor(), client.close
    if args.workers and args.workers > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn"))
        return pool, pool.shutdown
    return None, lambda: None


def _writable(directory: Path) -> Path:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".activetouch-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise CommandError(
            f"cannot write to output directory {directory}: {exc.strerror}"
        ) from None
    return directory


def _learn(args: argparse.Namespace) -> int:
    from activetouch.experiments import plots
    from activetouch.experiments.brute_force import brute_force_optimum
    from activetouch.experiments.learning import learn, load_config
    from activetouch.experiments.task_spec import TaskSpec
    from activetouch.search.registry import check_optimiser_name

    if args.resume is not None:
        config = load_config(args.resume)
        out = _writable(args.resume)
        spec = TaskSpec(config["task"], config["task_arguments"])
        kwargs = {k: config[k] for k in ("trials", "init", "samples", "runs", "seed", "evaluate")}
        optimiser, options = config["optimiser"], config["options"]
        _check_rig_arguments(args, online="online" in spec.arguments, resume=True)
        print(f"resuming {optimiser} on {config['task']} in {out}", file=sys.stderr)
    else:
        if args.task is None or args.optimiser is None:
            raise CommandError("give TASK and --optimiser, or --resume DIR")
        try:
            check_optimiser_name(args.optimiser)
        except ValueError as exc:
            raise CommandError(str(exc)) from None
        _check_rig_arguments(args, online=args.online, resume=False)
        if args.runs is None:
            args.runs = 1 if args.online else 10
        for name in ("trials", "runs", "samples"):
            if getattr(args, name) < 1:
                raise CommandError(f"--{name} must be >= 1, got {getattr(args, name)}")
        if args.optimiser.startswith("bayes") and args.trials < args.init:
            raise CommandError(f"--trials ({args.trials}) must be at least --init ({args.init})")
        if args.evaluate is not None and args.evaluate < 1:
            raise CommandError(f"--evaluate must be >= 1, got {args.evaluate}")
        out = _writable(args.out or Path("runs") / f"{args.task}-{args.optimiser}")
        arguments = _task_arguments(args)
        evaluate = args.evaluate
        if args.online:
            from activetouch.experiments.online import ONLINE_EVALUATE, online_arguments

            arguments["online"] = online_arguments(args.task, args.rig, args.robot, args.train)
            evaluate = ONLINE_EVALUATE if evaluate is None else evaluate
        spec = TaskSpec(args.task, arguments)
        kwargs = {
            "trials": args.trials,
            "init": args.init,
            "samples": args.samples,
            "runs": args.runs,
            "seed": args.seed,
            "evaluate": evaluate,
        }
        optimiser, options = args.optimiser, _options(args.option)
    online = "online" in spec.arguments
    if online and args.brute_force:
        raise CommandError("--brute-force needs offline data; it is not run online")
    executor, close = _executor(args)
    results: list = []
    session = contextlib.nullcontext(spec)
    if online:
        from activetouch.experiments.online import online_session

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
        if online:
            print(f"stopped; continue with: activetouch learn --resume {out}", file=sys.stderr)
        raise
    finally:
        close()
    task = spec.task
    names = list(task.param_names)
    optimum = None
    if getattr(args, "brute_force", None):
        t, f = _grid(args.brute_force)
        lo, hi = task.param_bounds
        optimum = brute_force_optimum(
            task,
            (np.linspace(lo[0], hi[0], t), np.linspace(lo[1], hi[1], f)),
            args.bf_samples,
            np.random.default_rng(np.random.SeedSequence([kwargs["seed"], 7])),
        )
        (out / "brute_force.json").write_text(json.dumps(optimum.to_dict()))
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
    return 0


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
    from activetouch.experiments.task_spec import TaskSpec

    t, f = _grid(args.grid)
    if args.samples < 1:
        raise CommandError(f"--samples must be >= 1, got {args.samples}")
    out = _writable(args.out or Path("runs") / f"{args.task}-surface")
    spec = TaskSpec(args.task, _task_arguments(args))
    task = spec.task
    lo, hi = task.param_bounds
    grid = (np.linspace(lo[0], hi[0], t), np.linspace(lo[1], hi[1], f))
    rng = np.random.default_rng(args.seed)
    start = time.perf_counter()
    bf = brute_force_optimum(task, grid, args.samples, rng, refine=args.refine)
    seconds = time.perf_counter() - start
    (out / "brute_force.json").write_text(
        json.dumps({**bf.to_dict(), "task": repr(task), "seconds": seconds})
    )
    names = tuple(task.param_names)
    plots.surface(
        bf.grid,
        bf.mean,
        out / "surface.png",
        names=names,
        mark=bf.theta,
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
        args.out.mkdir(parents=True, exist_ok=True)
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="the main job: learn the curvature policy with BO-UCB and compare with brute force",
        description=(
            "Build (or load cached) simulated curvature data, find the brute-force optimum of "
            "the active focal policy at c = 0.1, learn it with Bayesian optimisation (UCB, "
            "36 + 64 trials), and print how close the learned policy comes (on 20,000 fresh "
            "episodes) and whether it is within 5% of the optimum."
        ),
    )
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="where plots go")
    demo.add_argument("--seed", type=int, default=0, help="random seed")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(handler=_demo)

    task_options = argparse.ArgumentParser(add_help=False)
    task_options.add_argument(
        "--c",
        type=float,
        default=0.1,
        help="cost of one tap against one error (curvature, orientation)",
    )
    task_options.add_argument(
        "--weights",
        default="0.001,0.001,0.001",
        help="a,b,g weights of taps, active path and tracking error (contour)",
    )
    task_options.add_argument(
        "--threshold-min",
        type=float,
        help="lowest decision threshold searched (the dissertation uses 0.7 for orientation)",
    )
    task_options.add_argument(
        "--estimator",
        default="histogram",
        choices=("histogram", "particle"),
        help="the agent's Bayesian filter",
    )
    task_options.add_argument(
        "--data-seed", type=int, default=0, help="seed of the simulated TacTip data"
    )
    task_options.add_argument(
        "--max-steps", type=int, help="taps after which an episode must decide (default 50)"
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
        parents=[rig_options],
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
        parents=[task_options, rig_options],
        help="learn a policy's parameters by direct policy search",
        description=(
            "Run direct policy search on a task (curvature, orientation or contour) with any "
            "optimiser, --runs times. Writes one trial log per run, summary.json (each run's "
            "recommended parameters and their return estimated on fresh episodes) and plots to "
            "--out. A killed run continues with --resume DIR. With --online, every episode "
            "runs on a rig (--robot, --camera, --rig), the agent fitted on --train taps."
        ),
    )
    learn.add_argument("task", nargs="?", choices=_task_names(), help="the learning problem")
    learn.add_argument(
        "--optimiser",
        help="a registered optimiser (e.g. bayes-ucb, bayes-ei, xnes, snes, cmaes) or module:Class",
    )
    learn.add_argument("--trials", type=int, default=100, help="trials per run (BO: incl. --init)")
    learn.add_argument("--init", type=int, default=36, help="initial design of BO (6 x 6 = 36)")
    learn.add_argument("--samples", type=int, default=1, help="episodes averaged per trial")
    learn.add_argument("--runs", type=int, help="independent runs (10; 1 with --online)")
    learn.add_argument("--seed", type=int, default=0, help="seed of everything")
    learn.add_argument(
        "--evaluate", type=int, help="fresh episodes per recommendation (20000 or 100; 10 online)"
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
    parallel.add_argument("--workers", type=int, default=1, help="local worker processes")
    parallel.add_argument(
        "--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://127.0.0.1:8786"
    )
    learn.add_argument("--out", type=Path, help="output directory (default runs/TASK-OPTIMISER)")
    learn.add_argument("--resume", type=Path, metavar="DIR", help="continue an interrupted run")
    learn.add_argument(
        "--brute-force",
        metavar="TxF",
        help="also compute the brute-force optimum on a TxF grid, for the plots",
    )
    learn.add_argument("--bf-samples", type=int, default=200, help="episodes per brute-force cell")
    learn.add_argument("--no-progress", action="store_true", help="no progress bars")
    learn.set_defaults(handler=_learn)

    surface = sub.add_parser(
        "surface",
        parents=[task_options],
        help="the brute-force objective surface of a task",
        description="Mean return over a grid of policy parameters (figures 4.2 and 4.13).",
    )
    surface.add_argument("task", choices=_task_names(), help="the learning problem")
    surface.add_argument("--grid", default="20x40", help="grid size, thresholds x second parameter")
    surface.add_argument("--samples", type=int, default=100, help="episodes per grid point")
    surface.add_argument("--refine", type=int, default=8, help="best cells re-evaluated afresh")
    surface.add_argument(
        "--noise",
        action="store_true",
        help="also plot returns averaged over 1/10/100 episodes (figure 4.4)",
    )
    surface.add_argument("--seed", type=int, default=0, help="random seed")
    surface.add_argument("--out", type=Path, help="output directory (default runs/TASK-surface)")
    surface.set_defaults(handler=_surface)

    sim_abb = sub.add_parser(
        "sim-abb", help="serve a simulated ABB controller (RAPID socket protocol) until Ctrl-C"
    )
    sim_abb.add_argument("--port", type=int, default=5000, help="port (0 picks a free one)")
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``activetouch`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    start = time.perf_counter()
    try:
        status = args.handler(args)
    except (CommandError, ValueError, OSError) as exc:
        print(f"activetouch {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"activetouch {args.command}: interrupted", file=sys.stderr)
        return 130
    if args.command in ("demo", "learn", "surface", "collect"):
        print(f"finished in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
