"""curve-bo with and without its step guard on the headline problem, scored exactly.

Run by hand, from the project root (about 2 min per 50 runs on 2 processes):

    .venv/bin/python benchmarks/headline_step_guard.py --runs 50 --first-seed 4000

Each run is curve-bo's default (:class:`~activetouch.search.curve_bo.ThresholdCurveBO`)
on the harness of ``benchmarks/headline_variants.py``: curvature at c = 0.1, 100
single episodes, seed ``s`` for the optimiser and ``default_rng(1000 + s)`` for the
episodes. The guard (``step_guard``, docs/results.md 4.1.13) changes only the
recommendation, so one run gives both: its recommendation with the guard (the
default) and without (``step_guard=0``, the default of 4.1.12).

The scores are exact, not estimates from fresh episodes. The simulated sensor's
replay world holds one recording per class and position, so an episode is
determined by its class and start, and a policy's expected return is its mean
return over every (class, start) pair: 2,000 episodes per policy. The script
checks that premise (two sets of the engine's uniform draws must give the same
episodes) and stops if it does not hold.

``--steps`` prints, instead, the exact return and the share of episodes that
stall (run to the step limit) at thresholds 0.35-0.41 at four focal points of
the ridge. Otherwise it prints, for each recommendation rule: runs within 5% and 10% of the optimum
(-0.2132), the mean and worst return, the runs more than 25% short, and, over
the runs ten at a time, how many sets meet each clause of issue 16's acceptance
and all three; then the mean return of the recommendations for c = 1, 0.01 and
0.001 from the same runs.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

# the benchmarks are scripts: the one beside this one is importable by name
from headline_oracle import NEAR5, NEAR10, NEAR25, set_clauses

from activetouch.experiments import TaskSpec
from activetouch.search import Bounds
from activetouch.search.curve_bo import ThresholdCurveBO
from activetouch.tasks.focal_batch import EpisodeDraws
from activetouch.tasks.perception import FocalPerceptionTask
from activetouch.tasks.reward import bayes_risk_return

COSTS = (0.1, 1.0, 0.01, 0.001)
# each rule's step_guard for recommend (None: the optimiser's default)
RULES = {"with the step guard (default)": None, "without (step_guard=0)": 0.0}


def exact_returns(task: FocalPerceptionTask, thetas: np.ndarray, c: float) -> np.ndarray:
    """Expected return of each policy at cost ``c``: the mean over every (class, start), (n,)."""
    return np.array([float(np.mean(exact_episodes(task, theta, c)[0])) for theta in thetas])


def exact_episodes(
    task: FocalPerceptionTask, theta: np.ndarray, c: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return and taps of the policy ``theta`` in every (class, start) episode, (2000,) each."""
    world = task.world
    classes = np.repeat(np.arange(world.classes.size), world.positions.size)
    starts = np.tile(world.positions, world.classes.size)
    thresholds, focal = task.family.engine_parameters(np.tile(theta, (classes.size, 1)))
    batches = []
    for seed in (0, 1):
        uniforms = np.random.default_rng(seed).random((classes.size, task.max_steps))
        draws = EpisodeDraws(classes, starts, uniforms)
        batches.append(task.engine.run(thresholds, focal, max_steps=task.max_steps, draws=draws))
    first, second = batches
    if not (
        np.array_equal(first.taps, second.taps) and np.array_equal(first.correct, second.correct)
    ):
        raise RuntimeError(
            "the world's episodes depend on more than class and start: exact scoring does not apply"
        )
    return bayes_risk_return(first.taps, first.correct, c), first.taps


def print_steps() -> None:
    """Along the ridge: the exact return and the share of episodes that stall, by threshold."""
    task = TaskSpec("curvature", {"c": 0.1}).task
    thresholds = np.round(np.arange(0.35, 0.415, 0.01), 2)
    print("focal point (mm): return, stalled share (%) at thresholds", thresholds.tolist())
    for focal in (-23.0, -21.0, -19.0, -17.0):
        cells = []
        for t in thresholds:
            returns, taps = exact_episodes(task, np.array([t, focal]), task.c)
            cells.append(f"{returns.mean():.4f}, {100 * np.mean(taps >= task.max_steps):.2f}")
        print(f"{focal}: " + " | ".join(cells))


def one_run(seed: int) -> tuple[dict[str, dict[float, float]], int]:
    """One run's exact returns, by rule and by cost, and the taps its 100 episodes used."""
    import torch

    torch.set_num_threads(1)
    task = TaskSpec("curvature", {"c": 0.1}).task
    bo = ThresholdCurveBO(Bounds(*task.param_bounds), rng=seed, cost=task.c)
    rng = np.random.default_rng(1000 + seed)
    for _ in range(100):
        x = bo.ask()
        curves, returns = task.curves(x, [rng])
        bo.observe(curves)
        bo.tell(x, returns)
    scores: dict[str, dict[float, float]] = {}
    for name, guard in RULES.items():
        thetas = np.array([bo.recommend(c=c, step_guard=guard) for c in COSTS])
        values = [exact_returns(task, t[None], c)[0] for c, t in zip(COSTS, thetas, strict=True)]
        scores[name] = dict(zip(COSTS, map(float, values), strict=True))
    return scores, int(bo.curves.taps.sum())


def summary(values: np.ndarray) -> str:
    """Issue 16's figures for one rule's returns at c = 0.1 (runs in order)."""
    mean_ok, worst_ok, four_ok = set_clauses(values)
    return (
        f"within 5% {int(np.sum(values >= NEAR5))}, 10% {int(np.sum(values >= NEAR10))} "
        f"of {values.size}; mean {values.mean():.4f}, worst {values.min():.4f}; "
        f"{int(np.sum(values < NEAR25))} runs more than 25% short; of {mean_ok.size} sets of 10: "
        f"mean {int(mean_ok.sum())}, worst {int(worst_ok.sum())}, 4 of 10 {int(four_ok.sum())}, "
        f"all three {int((mean_ok & worst_ok & four_ok).sum())}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--first-seed", type=int, default=0, help="seeds first..first+runs-1")
    parser.add_argument("--steps", action="store_true", help="print the steps along the ridge")
    args = parser.parse_args()
    if args.steps:
        print_steps()
        return
    seeds = range(args.first_seed, args.first_seed + args.runs)
    with ProcessPoolExecutor(args.workers) as pool:
        res = list(pool.map(one_run, seeds))
    print(f"seeds {seeds.start}-{seeds.stop - 1}; taps per run {np.mean([r[1] for r in res]):.0f}")
    for name in RULES:
        values = np.array([r[0][name][0.1] for r in res])
        others = ", ".join(
            f"c = {c}: {np.mean([r[0][name][c] for r in res]):.4f}" for c in COSTS[1:]
        )
        print(f"{name}: {summary(values)}; other c (mean return) {others}", flush=True)


if __name__ == "__main__":
    main()
