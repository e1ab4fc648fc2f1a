"""Episode throughput of the tactile tasks (issues: touch data and tasks; 17, speed).

Run by hand:
    .venv/bin/python benchmarks/episodes.py [--only focal|contour|loop] [--loop-reference DIR]
Measures, once the simulated datasets and likelihood tables are cached:
- curvature episodes per second with the histogram-filter engine
  (:class:`~activetouch.tasks.focal_batch.FocalEngine`, its compiled kernel),
  at a fixed policy and at policies drawn over the whole parameter box, each
  beside the previous engine (numpy array operations over slots of episodes,
  ``FocalEngine.run(reference=True)``) run in the same invocation on the same
  draws, as a ratio, and checked to give the same episodes; wall-clock rates,
  and in brackets the rates from this process's CPU time (less sensitive to
  other processes sharing the cores);
- the time of a 20 x 40 x 100-sample curvature objective surface (one engine
  call) beside the previous engine's (the same draws, one call with
  ``reference=True``), and the same surface;
- the generic object-oriented loop (run_episode) on the curvature task, at one
  policy and over the box; with ``--loop-reference DIR`` (another checkout's
  package, e.g. ``git archive`` of the commit before a change) beside that
  checkout's loop in alternating subprocess rounds (each after a warm-up
  round; episodes per CPU second, generators made before the clock starts),
  as a ratio, with the episodes' digests compared;
- contour-following episodes per second with the engine
  (:class:`~activetouch.tasks.contour_batch.ContourEngine`, its compiled
  kernel) beside its numpy path (``run(reference=True)``) and the generic
  loop on the same per-episode draws (ratios; returns checked identical).
Pin BLAS to one thread (OPENBLAS_NUM_THREADS=1) for the figures in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import subprocess
import sys
import time

import numpy as np

from activetouch.tasks.contour import ContourTask
from activetouch.tasks.contour_batch import ContourDraws
from activetouch.tasks.focal_batch import EpisodeDraws, FocalBatch
from activetouch.tasks.perception import CurvatureTask
from activetouch.tasks.task import Task


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def timed_cpu(fn):
    """``fn()``, its wall-clock time and this process's CPU time, s."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def same(a: FocalBatch, b: FocalBatch) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("taps", "correct", "decision", "truth", "start")
    )


def engine_rates(task: CurvatureTask, thetas: np.ndarray, seed: int) -> str:
    """Episodes/s of the engine and of the reference on the same draws, and their ratio."""
    engine = task.engine
    thr, foc = task.family.engine_parameters(thetas)
    draws = EpisodeDraws.sample(
        engine.world, len(thetas), task.max_steps, np.random.default_rng(seed)
    )
    ref, t_ref, c_ref = timed_cpu(
        lambda: engine.run(thr, foc, max_steps=task.max_steps, draws=draws, reference=True)
    )
    new, t_new, c_new = timed_cpu(
        lambda: engine.run(thr, foc, max_steps=task.max_steps, draws=draws)
    )
    n = len(thetas)
    return (
        f"{n / t_new:,.0f} episodes/s (reference {n / t_ref:,.0f}, x{t_ref / t_new:.1f}; "
        f"CPU time: {n / c_new:,.0f} against {n / c_ref:,.0f}, x{c_ref / c_new:.1f}; "
        f"{new.taps.mean():.1f} taps/episode; identical: {same(new, ref)}; "
        f"load {os.getloadavg()[0]:.1f})"
    )


def reference_surface(task: CurvatureTask, grid: np.ndarray, samples: int, seed: int) -> np.ndarray:
    """The surface as ``task.surface`` computes it, on the previous (numpy) engine."""
    rng = np.random.default_rng(seed)
    thetas = np.repeat(grid, samples, axis=0)
    sizes = [min(20000, len(thetas) - i) for i in range(0, len(thetas), 20000)]
    draws = EpisodeDraws.concatenate(
        [EpisodeDraws.sample(task.engine.world, m, task.max_steps, rng) for m in sizes]
    )
    thr, foc = task.family.engine_parameters(thetas)
    batch = task.engine.run(thr, foc, max_steps=task.max_steps, draws=draws, reference=True)
    return batch.returns(task.c).reshape(-1, samples).mean(axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("focal", "contour", "loop"), help="one group of figures")
    parser.add_argument(
        "--loop-reference",
        metavar="DIR",
        help="time the generic loop beside the activetouch package under DIR as well",
    )
    parser.add_argument("--loop-case", type=int, help=argparse.SUPPRESS)  # a reference round
    args = parser.parse_args()
    if args.loop_case is not None:
        # a warm-up round first, as the in-process rounds have had: a fresh process's first
        # episodes pay for caches and lazy imports, which would favour the other side
        task = CurvatureTask(c=0.1)
        loop_case(task, args.loop_case)
        rate, digest = loop_case(task, args.loop_case)
        print(rate, digest)
        return
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, load average {os.getloadavg()[0]:.1f}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}"
    )
    if args.only == "contour":
        contour_rates(ContourTask(), episodes=2000, loop_episodes=20)
        return
    task, t_ready = timed(lambda: CurvatureTask(c=0.1))
    if args.only == "loop":
        loop_rates(task, args.loop_reference)
        return
    print(f"curvature task ready in {t_ready:.1f} s (cached data)")
    rng = np.random.default_rng(0)
    n = 50_000
    fixed = np.tile([0.35, -20.0], (n, 1))
    lo, hi = task.param_bounds
    spread = lo + (hi - lo) * rng.random((n, 2))
    task.run_batch(fixed[:2000], rng)  # warm up
    print(f"compiled, one thread, at (0.35, -20 mm): {engine_rates(task, fixed, 1)}")
    print(f"compiled, one thread, over the parameter box: {engine_rates(task, spread, 2)}")
    task.workers = 2
    _, t2 = timed(lambda: task.run_batch(spread, rng))
    print(f"compiled, two threads, over the parameter box: {n / t2:,.0f} episodes/s")
    task.workers = 1

    thresholds = np.linspace(0.01, 0.999, 20)
    focal = np.linspace(-40.0, 0.0, 40)
    grid = np.stack(np.meshgrid(thresholds, focal, indexing="ij"), axis=-1).reshape(-1, 2)
    ref, t_ref, c_ref = timed_cpu(lambda: reference_surface(task, grid, 100, 3))
    s, t_new, c_new = timed_cpu(
        lambda: task.surface(thresholds, focal, 100, np.random.default_rng(3))
    )
    print(
        f"20 x 40 x 100-sample surface: {t_new:.2f} s "
        f"(reference {t_ref:.2f} s, x{t_ref / t_new:.1f}; "
        f"CPU time {c_new:.2f} s against {c_ref:.2f} s, x{c_ref / c_new:.1f}; "
        f"load {os.getloadavg()[0]:.1f}; "
        f"identical: {np.array_equal(s.mean.ravel(), ref)}; best {s.argmax()[2]:.3f} at threshold "
        f"{s.argmax()[0]:.2f}, focal {s.argmax()[1]:.1f} mm)"
    )
    if args.only == "focal":
        return

    loop_rates(task, reference=None)
    contour_rates(ContourTask(), episodes=2000, loop_episodes=20)


LOOP_CASES = (("at (0.35, -20 mm)", 1000), ("over the parameter box", 300))
"""The generic loop's cases: policies and episodes per round."""


def loop_case(task: CurvatureTask, case: int) -> tuple[float, str]:
    """Episodes per CPU second of one round of a generic-loop case, and its episodes' digest."""
    m = LOOP_CASES[case][1]
    rng = np.random.default_rng(9)
    lo, hi = task.param_bounds
    thetas = np.tile([0.35, -20.0], (m, 1)) if case == 0 else lo + (hi - lo) * rng.random((m, 2))
    # the generators are made before the clock starts: a SeedSequence costs about a fifth
    # of a short episode, and it is numpy's time, not the loop's
    rngs = [np.random.default_rng([9, i]) for i in range(m)]
    # CPU time: on the shared machine, wall time mostly measures the other processes
    start = time.process_time()
    eps = [task.episode(th, r) for th, r in zip(thetas, rngs, strict=True)]
    t = time.process_time() - start
    seen = [
        (e.taps, e.decision.estimate["object"], [s.probability["object"] for s in e.states])
        for e in eps
    ]
    return m / t, hashlib.sha256(repr(seen).encode()).hexdigest()[:12]


def loop_rates(task: CurvatureTask, reference: str | None, rounds: int = 3) -> None:
    """The generic loop (run_episode) on the curvature task, episodes/s.

    With ``reference`` (a directory holding another checkout's ``activetouch``
    package, e.g. ``git archive`` of the commit before a change), the same
    rounds run alternately in a subprocess importing that package, and the
    medians are compared; the episodes' digests must agree.
    """
    for case, (label, _) in enumerate(LOOP_CASES):
        here, there, digests = [], [], set()
        for _ in range(rounds):
            rate, digest = loop_case(task, case)
            here.append(rate)
            digests.add(digest)
            if reference is not None:
                env = {**os.environ, "PYTHONPATH": reference}
                out = subprocess.run(
                    [sys.executable, __file__, "--loop-case", str(case)],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                ).stdout.split()
                there.append(float(out[0]))
                digests.add(out[1])
        line = f"generic loop (run_episode), {label}: {np.median(here):,.0f} episodes/s"
        if reference is not None:
            ratio = np.median(here) / np.median(there)
            line += (
                f" (reference {np.median(there):,.0f}, x{ratio:.2f}; "
                f"identical: {len(digests) == 1})"
            )
        print(line + f" (median of {rounds}, load {os.getloadavg()[0]:.1f})")


def contour_rates(task: ContourTask, episodes: int, loop_episodes: int) -> None:
    """Contour following: the engine beside its numpy path and the generic loop.

    The engine (its compiled kernel, ``task.batch``) and its numpy path
    (``ContourEngine.run(reference=True)``) run the same per-episode draws;
    the first ``loop_episodes`` candidates also run through the generic
    loop (``Task.batch``). All returns are checked equal to the engine's.
    """
    rng = np.random.default_rng(4)
    lo, hi = task.param_bounds
    engine, policy = task.engine, task.engine_policy
    task.batch(np.tile([0.5, 0.0], (10, 1)), [[np.random.default_rng(i)] for i in range(10)])
    for label, thetas in (
        ("over the parameter box", lo + (hi - lo) * rng.random((episodes, 2))),
        ("at (0.5, 0 deg)", np.tile([0.5, 0.0], (episodes, 1))),
    ):
        gens = [[np.random.default_rng([7, i])] for i in range(episodes)]
        fast, t_fast, c_fast = timed_cpu(lambda: task.batch(thetas, gens))  # noqa: B023
        draws = ContourDraws.per_episode(
            [np.random.default_rng([7, i]) for i in range(episodes)], policy.max_taps
        )
        thr, off = task.family.engine_parameters(thetas)
        ref, t_ref, c_ref = timed_cpu(
            lambda: engine.run(thr, off, policy, draws=draws, reference=True)  # noqa: B023
        )
        gens = [[np.random.default_rng([7, i])] for i in range(loop_episodes)]
        loop, t_loop = timed(lambda: Task.batch(task, thetas[:loop_episodes], gens))  # noqa: B023
        rate, loop_rate = episodes / t_fast, loop_episodes / t_loop
        same_ref = np.array_equal(fast.ravel(), ref.returns(task.a, task.b, task.g))
        print(
            f"contour following (50 iterations), {label}: {rate:,.0f} episodes/s "
            f"(numpy path {episodes / t_ref:,.0f}, x{t_ref / t_fast:.2f}; CPU time: "
            f"{episodes / c_fast:,.0f} against {episodes / c_ref:,.0f}, x{c_ref / c_fast:.2f}; "
            f"identical: {same_ref}; generic loop {loop_rate:,.1f}, x{rate / loop_rate:.0f}; "
            f"identical: {np.array_equal(fast[:loop_episodes], loop)}; "
            f"load {os.getloadavg()[0]:.1f})"
        )


if __name__ == "__main__":
    main()
