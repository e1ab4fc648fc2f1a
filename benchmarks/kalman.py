"""Speed of the Kalman (UKF bank) agent's tap: the information form against filterpy.

The bank of :class:`~activetouch.estimators.KalmanFilter` as the Kalman
agent builds it (``activetouch.tasks.agents.KalmanAgent``), on B.2- and
B.3-shaped neural models (6-50-254: five cylinders x 40 mm in 25 segments,
125 filters; 3-100-254: edge angle x 19.5 mm in 36 x 10 segments, 360
filters), trained for a few iterations on synthetic taps (evaluation time
does not depend on the weights' values). One tap is a ``predict`` (a move)
and an ``update`` (the 254-value observation).

Both implementations run in the same invocation, so the ratio holds on a
busy machine: the information-form update of the whole bank (the default)
and the reference, one filterpy ``UnscentedKalmanFilter`` per hypothesis
(``reference=True``), which inverts a 254 x 254 innovation covariance per
filter per tap. The script also prints the largest difference between the
two posteriors after the timed taps.

Run from the repository root: ``python benchmarks/kalman.py`` (about a
minute; ``--reference-taps`` sets how many of the slow reference taps are
timed; ``--default-threads`` leaves ``OPENBLAS_NUM_THREADS`` as it is).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

if "--default-threads" not in sys.argv:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: benchmarks/particle.py

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from particle import b2_model

from activetouch.actions import Move
from activetouch.beliefs import ContinuousVariable, StateSpace
from activetouch.estimators import (
    AngleRandomWalk,
    CompositeMotion,
    KalmanFilter,
    NeuralGaussianLikelihood,
    Translation,
)

TARGET_MS = 20.0


def b3_model(rng: np.random.Generator) -> tuple[StateSpace, NeuralGaussianLikelihood]:
    """A 3-100-254 network over edge angle (periodic, degrees) x position (mm), as in B.3."""
    space = StateSpace(
        [
            ContinuousVariable("angle", 0.0, 360.0, 10.0, periodic=True),
            ContinuousVariable("position", 0.0, 19.5, resolution=0.5),
        ]
    )
    n = 1000
    states = {"angle": rng.uniform(0, 360, n), "position": rng.uniform(0, 19.5, n)}
    pins = np.linspace(0, 19.5, 127)
    a = np.radians(states["angle"])[:, None]
    edge = np.tanh(pins - states["position"][:, None])
    taps = np.concatenate([np.cos(a) * edge, np.sin(a) * edge], axis=1)
    taps = taps + rng.normal(0, 0.05, (n, 254))
    model = NeuralGaussianLikelihood(space, hidden_sizes=(100,), max_iterations=20)
    return space, model.fit(states, taps, rng)


def bank(name: str, reference: bool):
    """The agent's bank for one task, its truth and the move per tap."""
    rng = np.random.default_rng(0)
    if name == "cylinders":
        space, model = b2_model(rng)
        model.variance = 0.01
        motion = Translation("position", noise_scale=0.01)
        segments = {"position": 25}
        truth = {"object": np.array([3.0]), "position": np.array([-20.3])}
    else:
        space, model = b3_model(rng)
        model.variance = 0.01
        motion = CompositeMotion(
            Translation("position", noise_scale=0.01, noise_offset=1.0),
            AngleRandomWalk("angle", "position", 0.5, 1.0, 360.0),
        )
        segments = {"angle": 36, "position": 10}
        truth = {"angle": np.array([123.0]), "position": np.array([9.1])}
    f = KalmanFilter(space, model, motion, segments=segments, reference=reference)
    return f, model, truth


def taps(name: str, reference: bool, n: int) -> tuple[np.ndarray, KalmanFilter]:
    """CPU milliseconds of each of ``n`` taps (predict + update), after a first update."""
    f, model, truth = bank(name, reference)
    rng = np.random.default_rng(1)
    noise = np.sqrt(model.noise_variance)
    f.update(model.mean_observation(truth)[0] + rng.normal(0, noise))
    out = np.empty(n)
    for i in range(n):
        truth["position"] = truth["position"] + 0.1
        z = model.mean_observation(truth)[0] + rng.normal(0, noise)
        start = time.process_time()  # CPU time: see benchmarks/particle.py's timed()
        f.predict(Move({"position": 0.1}))
        f.update(z)
        out[i] = (time.process_time() - start) * 1e3
    return out, f


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--taps", type=int, default=50, help="timed information-form taps")
    parser.add_argument("--reference-taps", type=int, default=2, help="timed filterpy taps")
    parser.add_argument("--tasks", nargs="+", default=["cylinders", "edge"])
    parser.add_argument(
        "--default-threads", action="store_true", help="leave OPENBLAS_NUM_THREADS as it is"
    )
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.1f}, Python {platform.python_version()}, numpy {np.__version__}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}"
    )
    print(f"{'task':10s} {'filters':>7s} {'info ms':>9s} {'filterpy ms':>12s} {'ratio':>7s}  diff")
    print("(CPU time per tap, median)")
    for name in args.tasks:
        # same taps for both: the reference's first taps are compared with the fast one's
        ref_ms, ref = taps(name, True, args.reference_taps)
        fast_ms, fast = taps(name, False, args.reference_taps)
        more, _ = taps(name, False, args.taps)
        a, b = fast.belief, ref.belief
        diff = max(
            np.abs(a.means - b.means).max(),
            np.abs(a.weights - b.weights).max(),
        )
        info = np.median(np.concatenate([fast_ms, more]))
        filterpy = np.median(ref_ms)
        verdict = "under" if info <= TARGET_MS else "OVER"
        print(
            f"{name:10s} {len(a):7d} {info:9.2f} {filterpy:12.1f} {filterpy / info:7.0f}x  "
            f"{diff:.1e} (means, weights); {verdict} the {TARGET_MS:.0f} ms target"
        )


if __name__ == "__main__":
    main()
