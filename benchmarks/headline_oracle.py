"""How often an oracle meets issue 16's acceptance: every episode at a best focal point.

Run by hand, from the project root (about a minute):

    .venv/bin/python benchmarks/headline_oracle.py
    .venv/bin/python benchmarks/headline_oracle.py --focal -21.6 --runs 1000

Issue 16 asks of 10 learning runs (curvature, c = 0.1, 100 episodes each)
a mean return within 10% of the brute-force optimum (-0.2132), every run
within 25% and at least 4 runs within 5%. This script bounds what the
threshold half of that search can do. Its oracle knows a focal point on the
ridge and spends all 100 episodes of a run there, each run to the cap 0.6
(so every threshold up to 0.6 is observed in every episode, as
``ThresholdCurveBO`` observes them), and then picks the threshold by one of
a few rules from those 100 curves. Each pick is scored with the true return
of that threshold at that focal point, from an independent set of
``--pool`` episodes. The runs are grouped in sets of 10, as the criterion
groups them, and the script prints the share of sets that meet each part of
it and the whole. A real optimiser also has to find the ridge from the same
100 episodes, so it cannot expect to do better than the best of these rules
at the best of these focal points (docs/results.md 4.1.10).

The rules (``RULES``): the threshold of the largest mean return; of the
largest mean over a window of +-0.02 (``ThresholdCurveBO``'s ``margin``); the
first one 0.01 or 0.02 below the largest mean; and the largest mean below
the lowest threshold at which any of the 100 episodes needed a third tap
(the step where episodes start to run on, sometimes to 50 taps).

First it reports, at a few focal points (``--stuck``), the episodes that
never reach the cap: the MAP probability of such an episode stops at one of
a few levels and the episode runs to the step limit; the lowest level at a
focal point is where its returns fall off.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

from activetouch.experiments import TaskSpec
from activetouch.tasks.perception import FocalPerceptionTask
from activetouch.tasks.threshold_curves import ThresholdCurves

OPTIMUM = -0.2132
#: Issue 16's levels: returns within 5%, 10% and 25% of the optimum.
NEAR5, NEAR10, NEAR25 = (OPTIMUM * (1 + f) for f in (0.05, 0.10, 0.25))
#: The thresholds the oracle chooses from: ``ThresholdCurveBO``'s grid for the cap 0.6.
THRESHOLDS = np.round(np.arange(0.01, 0.6001, 0.01), 3)
CAP = 0.6


def _argmax(mean: np.ndarray, taps: np.ndarray) -> int:
    return int(np.argmax(mean))


def _window(mean: np.ndarray, taps: np.ndarray) -> int:
    kernel = np.ones(5)
    counts = np.convolve(np.ones_like(mean), kernel, mode="same")
    return int(np.argmax(np.convolve(mean, kernel, mode="same") / counts))


def _below(step: int) -> Callable[[np.ndarray, np.ndarray], int]:
    def rule(mean: np.ndarray, taps: np.ndarray) -> int:
        return max(int(np.argmax(mean)) - step, 0)

    return rule


def _below_third_tap(mean: np.ndarray, taps: np.ndarray) -> int:
    late = (taps > 2).any(axis=0)
    first_late = int(np.argmax(late)) if late.any() else mean.size
    best = int(np.argmax(mean))
    return best if first_late == 0 else min(best, int(np.argmax(mean[:first_late])))


RULES: dict[str, Callable[[np.ndarray, np.ndarray], int]] = {
    "largest mean": _argmax,
    "window +-0.02": _window,
    "0.01 below": _below(1),
    "0.02 below": _below(2),
    "below a third tap": _below_third_tap,
}


def episodes(task: FocalPerceptionTask, focal: float, n: int, seed: int) -> ThresholdCurves:
    """``n`` curves at ``focal`` run to the cap, each episode from its own generator."""
    seeds = np.random.default_rng(seed).integers(2**32, size=n)
    curves, _ = task.curves(
        np.tile([CAP, focal], (n, 1)), [np.random.default_rng(s) for s in seeds]
    )
    return curves


def stuck(curves: ThresholdCurves) -> tuple[float, np.ndarray]:
    """The share of episodes that never reach the cap, and the highest probability each reached."""
    top = curves.highest
    never = top < CAP
    return float(never.mean()), top[never]


def set_clauses(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Issue 16's three clauses for each set of 10 runs' returns (``values`` in run order).

    Whether the set's mean is within 10% of the optimum, its worst run within
    25%, and at least 4 of its runs within 5%; one entry per whole set.
    """
    sets = np.asarray(values)[: len(values) // 10 * 10].reshape(-1, 10)
    return (
        sets.mean(axis=1) >= NEAR10,
        sets.min(axis=1) >= NEAR25,
        (sets >= NEAR5).sum(axis=1) >= 4,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--focal",
        type=float,
        nargs="+",
        default=[-23.4, -21.6, -19.6, -17.6],
        help="focal points on the ridge (mm)",
    )
    parser.add_argument("--runs", type=int, default=500, help="oracle runs per focal point")
    parser.add_argument("--episodes", type=int, default=100, help="episodes per run")
    parser.add_argument("--pool", type=int, default=20_000, help="episodes per pool")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--stuck",
        type=float,
        nargs="*",
        default=[-36.0, -30.0, -25.0, -23.4, -21.6, -19.6, -17.6, -12.4, -6.0],
        help="focal points (mm) at which to report the episodes that never reach the cap",
    )
    args = parser.parse_args()
    if args.runs % 10:
        parser.error(f"--runs must be a multiple of 10 (sets of 10 runs), got {args.runs}")
    task = TaskSpec("curvature", {"c": 0.1}).task
    c = task.c
    if args.stuck:
        print(f"episodes that never reach the cap {CAP} (run to the step limit), of {args.pool}:")
        print("| focal (mm) | share | highest probability they reached: lowest, 10%, median |")
        print("|---|---|---|")
        for focal in args.stuck:
            share, top = stuck(episodes(task, focal, args.pool, args.seed))
            levels = np.quantile(top, [0.0, 0.1, 0.5]) if top.size else np.full(3, np.nan)
            print(f"| {focal:g} | {share:.4f} | " + ", ".join(f"{v:.3f}" for v in levels) + " |")
    print(
        f"criterion per set of 10 runs: mean >= {NEAR10:.4f}, every run >= {NEAR25:.4f}, "
        f">= 4 runs >= {NEAR5:.4f}"
    )
    print(
        "| focal (mm) | best threshold, true return | rule | mean | runs within 5% "
        "| runs within 25% | sets: mean | sets: worst | sets: 4 of 10 | sets: all |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k, focal in enumerate(args.focal):
        drawn = episodes(task, focal, args.pool, args.seed + 2 * k)
        truth = episodes(task, focal, args.pool, args.seed + 2 * k + 1).returns(c, THRESHOLDS)
        truth = truth.mean(axis=0)
        returns = drawn.returns(c, THRESHOLDS)
        taps = drawn.outcomes(THRESHOLDS)[0]
        rng = np.random.default_rng(args.seed)
        picks: dict[str, list[float]] = {name: [] for name in RULES}
        for _ in range(args.runs):
            run = rng.choice(args.pool, args.episodes, replace=False)
            mean = returns[run].mean(axis=0)
            for name, rule in RULES.items():
                picks[name].append(float(truth[rule(mean, taps[run])]))
        best = int(np.argmax(truth))
        for name, values in picks.items():
            v = np.asarray(values)
            mean_ok, worst_ok, four_ok = set_clauses(v)
            print(
                f"| {focal:g} | {THRESHOLDS[best]:.2f}, {truth[best]:.4f} | {name} "
                f"| {v.mean():.4f} "
                f"| {np.mean(v >= NEAR5):.2f} | {np.mean(v >= NEAR25):.3f} | {mean_ok.mean():.2f} "
                f"| {worst_ok.mean():.2f} | {four_ok.mean():.2f} "
                f"| {(mean_ok & worst_ok & four_ok).mean():.2f} |"
            )


if __name__ == "__main__":
    main()
