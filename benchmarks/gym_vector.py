"""Throughput of the batched Gymnasium environment against a SyncVectorEnv of single ones.

    python benchmarks/gym_vector.py                 # 64 episodes at once, 200 steps
    python benchmarks/gym_vector.py --envs 256 --steps 100

Both run the same random actions on the curvature task from the same seed
(their observations are asserted equal), in the same invocation, and the
script prints environment steps per second of each and their ratio.
"""

import argparse
import time

import gymnasium as gym
import numpy as np

from activetouch.envs import DECIDE, PerceptionEnv, PerceptionVectorEnv
from activetouch.tasks.perception import CurvatureTask


def run(envs, actions: np.ndarray) -> tuple[float, dict]:
    obs, _ = envs.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        obs, *_ = envs.step(a)
    return time.perf_counter() - start, obs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    task = CurvatureTask(c=0.1)
    targets = np.linspace(-40.0, 0.0, 9)
    rng = np.random.default_rng(0)
    actions = rng.integers(1 + targets.size, size=(args.steps, args.envs))
    actions[rng.random(actions.shape) < 0.2] = DECIDE
    batched = PerceptionVectorEnv(task, args.envs, targets=targets)
    sync = gym.vector.SyncVectorEnv([lambda: PerceptionEnv(task, targets=targets)] * args.envs)
    t_sync, o_sync = run(sync, actions)
    t_batched, o_batched = run(batched, actions)
    assert all(np.array_equal(o_sync[k], o_batched[k]) for k in o_sync)
    n = args.steps * args.envs
    print(f"SyncVectorEnv of PerceptionEnv: {n / t_sync:10.0f} steps/s")
    print(f"PerceptionVectorEnv:            {n / t_batched:10.0f} steps/s")
    print(
        f"ratio (batched / sync): {t_sync / t_batched:.1f}x, {args.envs} envs x {args.steps} steps"
    )


if __name__ == "__main__":
    main()
