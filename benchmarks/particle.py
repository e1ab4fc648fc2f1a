"""Speed of the particle filter with the neural observation model of appendix B.2.

Times, for 500 particles over object (5 cylinders) x position (-40..0 mm)
and a 6-50-254 network (127 pins x 2 mean displacements):

- the neural log-likelihood of one tap under 500 states (numpy with the
  Gram-matrix expansion, as used), the plain residual computation in numpy,
  and the same network evaluated in torch, for comparison;
- one filter step, ``predict`` (systematic resampling with 10% respawned,
  B.2 translation) plus ``update`` (the neural likelihood), and each half;
- the agent-state summary read after every step;
- a 10-tap episode as the particle agent runs it (500 particles, 20,000
  prior particles weighed by the first tap: reset, update, summary, then
  nine predict + update + summary);
- each beside its reference, measured in the same invocation, as a ratio:
  the previous implementation, which resampled with filterpy's Python loop
  (``ParticleFilter(reference=True)``, the same indices) and evaluated the
  hidden layer with ``np.tanh`` (``NeuralGaussianLikelihood.compiled =
  False``, the same bits), so the same episode; and for the episode also the
  default random prior against a fixed prior (``fixed_prior=0``: the first
  tap on prepared states).

``--curve`` adds the cost curve of docs/benchmarks.md: update (likelihood of
every particle plus the weight update) and predict time against the number
of particles, 1,000 to 100,000, as a table, and a plot with ``--plot PATH``.

The network is trained for a few iterations on synthetic B.2-shaped data:
evaluation time does not depend on the weights' values.

Run from the repository root: ``python benchmarks/particle.py``.

The matrices are small, and on a busy machine a multi-threaded BLAS makes
them slower, not faster: once a larger product has woken OpenBLAS's threads,
small ones wait on busy cores (on a shared 2-core machine the step's median
went from 0.5 ms to 10 ms). This script therefore runs with one BLAS thread
unless ``OPENBLAS_NUM_THREADS`` is already set; run many episodes in
parallel processes instead. The setting is printed with the figures;
``--default-threads`` leaves the environment's setting alone (numpy's
default is one OpenBLAS thread per core).
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import sys
import time

if "--default-threads" not in sys.argv:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # must precede the numpy import

import numpy as np
import torch

from activetouch.actions import Move
from activetouch.beliefs import ContinuousVariable, DiscreteVariable, StateSpace
from activetouch.estimators import (
    GaussianMeanLikelihood,
    KLDSampling,
    NeuralGaussianLikelihood,
    ParticleFilter,
    Translation,
)

TARGET_UPDATE_MS = 0.3
TARGET_EPISODE_MS = 10.0
CURVE = (1000, 2000, 5000, 10000, 20000, 50000, 100000)


def b2_model(rng: np.random.Generator) -> tuple[StateSpace, NeuralGaussianLikelihood]:
    space = StateSpace(
        [
            DiscreteVariable("object", [1, 2, 3, 4, 5]),
            ContinuousVariable("position", -40.0, 0.0, resolution=0.4),
        ]
    )
    n = 1000
    states = {"object": rng.integers(1, 6, n).astype(float), "position": rng.uniform(-40, 0, n)}
    pins = np.linspace(-40, 0, 127)
    bump = np.exp(-((pins - states["position"][:, None]) ** 2) / (4 * states["object"][:, None]))
    taps = np.concatenate([bump, bump * 0.5], axis=1) + rng.normal(0, 0.05, (n, 254))
    model = NeuralGaussianLikelihood(space, hidden_sizes=(50,), max_iterations=20)
    return space, model.fit(states, taps, rng)


CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
CLOCK = [time.process_time]  # set by --clock


def timed(fn, repeats: int) -> np.ndarray:
    """Time of each of ``repeats`` calls, in ms (after a warm-up), on the ``--clock``.

    On a shared machine the scheduler takes the CPU away for tens of
    milliseconds at a time, which a wall clock charges to whatever call was
    running; the process's CPU time (the default) does not, and equals the
    wall time on an idle machine with one BLAS thread.
    """
    clock = CLOCK[0]
    for _ in range(min(20, repeats)):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t = clock()
        fn()
        out[i] = clock() - t
    return out * 1e3


def torch_evaluation(model: NeuralGaussianLikelihood, states, z):
    """The same log-likelihood through a torch network (what numpy evaluation replaces)."""
    w = {k: torch.from_numpy(v) for k, v in model._weights.items()}
    net = torch.nn.Sequential(
        torch.nn.Linear(model.n_inputs, model.hidden_size),
        torch.nn.Tanh(),
        torch.nn.Linear(model.hidden_size, model.n_outputs),
    ).double()
    net.load_state_dict({k: w[k] for k in ("0.weight", "0.bias", "2.weight", "2.bias")})
    zn = torch.from_numpy((z - model._weights["output_mid"]) / model._weights["output_half"])

    def run():
        x = (torch.from_numpy(model.encode(states)) - w["input_mid"]) / w["input_half"]
        with torch.no_grad():
            d = net(x) - zn
        return -0.5 * (d * d).sum(dim=1)

    return run


def numpy_tanh(model: NeuralGaussianLikelihood) -> NeuralGaussianLikelihood:
    """The same model evaluating its hidden layer with ``np.tanh`` (the previous implementation)."""
    out = copy.copy(model)
    out.compiled = False
    return out


def episode_runner(
    model, space, fixed: bool, reference: bool, kld: bool = False, initial: int = 20000
):
    """A function running one 10-tap episode (a new Generator each time, seeded in turn).

    ``reference``: the previous implementation, filterpy's resampling and ``np.tanh``.
    """
    f = ParticleFilter(
        space,
        numpy_tanh(model) if reference else model,
        Translation("position", noise_scale=0.01),
        n_particles=500,
        initial_particles=initial,
        fixed_prior=0 if fixed else None,
        kld=KLDSampling() if kld else None,
        reference=reference,
    )
    taps = [
        model.mean_observation({"object": np.array([3.0]), "position": np.array([-20.0 + t])})[0]
        for t in np.arange(10) * 0.4
    ]
    move = Move({"position": 0.4})
    seeds = iter(range(10**9))

    def run():
        f.reset(np.random.default_rng(next(seeds)))
        f.update(taps[0])
        f.summary()
        for z in taps[1:]:
            f.predict(move)
            f.update(z)
            f.summary()
        return f

    return run


def curve_row(model, space, z, n: int, repeats: int) -> tuple[int, float, float, float, float]:
    """At ``n`` particles: update, prepared update, predict and reference predict (ms)."""
    move = Move({"position": 0.05})
    motion = Translation("position", noise_scale=0.01)
    f = ParticleFilter(space, model, motion, n)
    ref = ParticleFilter(space, model, motion, n, reference=True)
    prepared = ParticleFilter(space, model, motion, n, fixed_prior=0)
    for g in (f, ref, prepared):
        g.reset(np.random.default_rng(1))
        g.update(z)
    return (
        n,
        float(np.median(timed(lambda: f.update(z), repeats))),
        # no predict in between: the prior is still the prepared one
        float(np.median(timed(lambda: prepared.update(z), repeats))),
        float(np.median(timed(lambda: f.predict(move), repeats))),
        float(np.median(timed(lambda: ref.predict(move), max(3, repeats // 4)))),
    )


def curve(model, space, z, repeats: int) -> list[tuple[int, float, float, float, float]]:
    """:func:`curve_row` for every particle count of :data:`CURVE`."""
    return [curve_row(model, space, z, n, max(5, repeats * 500 // n)) for n in CURVE]


def plot_curve(rows, path: str, note: str, clock: str = "cpu") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r[0] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    styles = [
        ("update: likelihood of every particle + weights", 1, "o-", "tab:blue"),
        ("update on a prepared (fixed) prior", 2, "s-", "tab:green"),
        ("predict: resample (vectorised) + move", 3, "^-", "tab:orange"),
        ("predict, reference (filterpy's resampling loop)", 4, "v--", "tab:red"),
    ]
    for label, col, style, colour in styles:
        ax.loglog(n, [r[col] for r in rows], style, color=colour, label=label)
    ax.loglog(n, n / n[0] * rows[0][1], ":", color="grey", label="linear in particles")
    ax.set_xlabel("particles")
    ax.set_ylabel(f"{'CPU' if clock == 'cpu' else 'wall'} time per call (ms, median)")
    ax.set_title("Particle filter cost, 6-50-254 neural model (B.2)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.text(0.01, 0.01, note, fontsize=7, color="grey")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2000, help="timed calls per figure")
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--episodes", type=int, default=100, help="timed episodes per figure")
    parser.add_argument("--curve", action="store_true", help="also time 1k-100k particles")
    parser.add_argument("--plot", help="write the cost curve's plot here (with --curve)")
    parser.add_argument(
        "--default-threads", action="store_true", help="leave OPENBLAS_NUM_THREADS as it is"
    )
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu", help="what is timed")
    args = parser.parse_args()
    CLOCK[0] = CLOCKS[args.clock]

    rng = np.random.default_rng(0)
    space, model = b2_model(rng)
    motion = Translation("position", noise_scale=0.01)
    f = ParticleFilter(space, model, motion, n_particles=args.particles)
    f.reset(np.random.default_rng(1))
    z = model.mean_observation({"object": np.array([3.0]), "position": np.array([-20.0])})[0]
    f.update(z)
    states = f.belief.states
    move = Move({"position": 0.05})

    reference_model = numpy_tanh(model)
    ref = ParticleFilter(space, reference_model, motion, n_particles=args.particles, reference=True)
    ref.reset(np.random.default_rng(1))
    ref.update(z)

    def step():
        f.predict(move)
        f.update(z)

    def reference_step():
        ref.predict(move)
        ref.update(z)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch_ms = timed(torch_evaluation(model, states, z), args.repeats)
    torch.set_num_threads(threads)
    rows = [
        (
            "neural log-likelihood, numpy (used)",
            timed(lambda: model.log_likelihood(z, states), args.repeats),
        ),
        (
            "  reference: np.tanh",
            timed(lambda: reference_model.log_likelihood(z, states), args.repeats),
        ),
        (
            "neural log-likelihood, numpy residuals",
            timed(lambda: GaussianMeanLikelihood.log_likelihood(model, z, states), args.repeats),
        ),
        ("neural log-likelihood, torch (1 thread)", torch_ms),
        ("filter step: predict + update", timed(step, args.repeats)),
        (
            "  reference step (filterpy resampling, np.tanh)",
            timed(reference_step, args.repeats),
        ),
        ("  predict (resample, respawn, move)", timed(lambda: f.predict(move), args.repeats)),
        ("  reference predict", timed(lambda: ref.predict(move), args.repeats)),
        ("  update (neural likelihood)", timed(lambda: f.update(z), args.repeats)),
        ("  reference update (np.tanh)", timed(lambda: ref.update(z), args.repeats)),
        ("summary (agent state)", timed(f.summary, args.repeats)),
    ]
    episodes = [
        (name, timed(episode_runner(model, space, *how), args.episodes))
        for name, *how in (
            ("episode, reference (filterpy, np.tanh)", False, True),
            ("episode (random prior, as Table B.1)", False, False),
            ("episode (fixed prior, fixed_prior=0)", True, False),
            ("episode (fixed prior and KLD-sampling)", True, False, True),
        )
    ]
    rows += episodes
    arch = f"{model.n_inputs}-{model.hidden_size}-{model.n_outputs}"
    print(f"particle filter, {args.particles} particles, {arch} network, {args.repeats} calls each")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}, torch {torch.__version__}"
    )
    print(f"{args.clock + ' time':48s} {'median ms':>10s} {'p10 ms':>8s} {'p90 ms':>8s}")
    for name, ms in rows:
        p10, p50, p90 = np.percentile(ms, [10, 50, 90])
        print(f"{name:48s} {p50:10.3f} {p10:8.3f} {p90:8.3f}")
    print(
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    median = {name: float(np.median(ms)) for name, ms in rows}
    step = median["filter step: predict + update"]
    ref_step = median["  reference step (filterpy resampling, np.tanh)"]
    print(f"step: {step:.3f} ms, reference {ref_step:.3f} ms: {ref_step / step:.2f}x faster")
    update = median["  update (neural likelihood)"]
    ref_update = median["  reference update (np.tanh)"]
    verdict = "under" if update <= TARGET_UPDATE_MS else "OVER"
    print(
        f"update: {update:.3f} ms, reference {ref_update:.3f} ms: {ref_update / update:.2f}x "
        f"faster, {verdict} the {TARGET_UPDATE_MS} ms target"
    )
    ref_ep, ep, fixed, kld = (median[name] for name, _ in episodes)
    for name, value in (("random prior", ep), ("fixed prior", fixed), ("fixed prior + KLD", kld)):
        verdict = "under" if value <= TARGET_EPISODE_MS else "OVER"
        print(
            f"episode, {name}: {value:.2f} ms, reference {ref_ep:.2f} ms: "
            f"{ref_ep / value:.2f}x faster, {verdict} the {TARGET_EPISODE_MS} ms target"
        )
    if args.curve:
        table = curve(model, space, z, max(20, args.repeats // 10))
        print(
            f"{'particles':>9s} {'update ms':>10s} {'prepared ms':>12s} {'predict ms':>11s} "
            f"{'ref predict ms':>15s} {'ratio':>6s}"
        )
        for n, up, prep, pred, ref_pred in table:
            print(
                f"{n:9d} {up:10.3f} {prep:12.3f} {pred:11.3f} {ref_pred:15.3f} "
                f"{ref_pred / pred:6.1f}"
            )
        if args.plot:
            note = (
                f"{platform.machine()}, {os.cpu_count()} shared cores, load average "
                f"{os.getloadavg()[0]:.1f}, OPENBLAS_NUM_THREADS="
                f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}"
            )
            plot_curve(table, args.plot, note, args.clock)
            print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
