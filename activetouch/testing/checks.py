"""Conformance checkers: does a component keep the contract of its role, in numbers?

Each ``check_*`` function exercises one role's documented contract (shapes,
normalisation, determinism under a seed, reset semantics, bounds) on data
the caller supplies and raises :class:`ConformanceError` naming the first
rule that fails. They return ``None`` when every rule holds.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from activetouch.actions import Action, Decision, Move
from activetouch.beliefs import AgentState
from activetouch.estimators import MotionModel, ObservationModel, StateEstimator
from activetouch.policies import DecisionMaker, PolicyContext, PolicyFamily
from activetouch.search.bounds import Bounds
from activetouch.search.optimiser import Optimiser
from activetouch.tasks.task import Task
from activetouch.tasks.world import World


class ConformanceError(AssertionError):
    """A component breaks a rule of its role's contract; the message names the rule."""


def _fail(checker: str, component: Any, rule: str, detail: str = "") -> None:
    name = type(component).__name__
    raise ConformanceError(f"{checker}({name}): {rule}" + (f" ({detail})" if detail else ""))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


def _run_estimator(
    f: StateEstimator, rng: np.random.Generator, observations: Sequence, moves: Sequence[Move]
) -> list[AgentState]:
    f.reset(rng)
    out = []
    for i, z in enumerate(observations):
        if i > 0:
            f.predict(moves[i - 1])
        f.update(z)
        out.append(f.summary())
    return out


def check_state_estimator(
    make: Callable[[], StateEstimator],
    observations: Sequence[Any],
    moves: Sequence[Move],
    seed: int = 0,
) -> None:
    """Check a :class:`~activetouch.estimators.StateEstimator` against its contract.

    Parameters
    ----------
    make : callable
        Returns a fresh estimator.
    observations : sequence
        Observations to absorb, one per step (at least two).
    moves : sequence of Move
        The moves between them (one fewer).
    seed : int
        Seed of the generators given to ``reset``.

    Examples
    --------
    >>> from activetouch.tasks import ToyWorld
    >>> from activetouch.estimators import HistogramFilter
    >>> world = ToyWorld()
    >>> rng = np.random.default_rng(0)
    >>> taps = [world.reset(rng), world.act(Move({"position": 1.0}))]
    >>> check_state_estimator(lambda: HistogramFilter(world.axes, world.exact_likelihood()),
    ...                       taps, [Move({"position": 1.0})])
    """
    name = "check_state_estimator"
    if len(observations) < 2 or len(moves) != len(observations) - 1:
        raise ValueError("give at least two observations and one move fewer")
    f = make()
    if not isinstance(f, StateEstimator):
        _fail(name, f, "is a StateEstimator subclass")
    f.reset(np.random.default_rng(seed))
    s = f.summary()
    if not isinstance(s, AgentState):
        _fail(name, f, "summary() returns an AgentState", type(s).__name__)
    if s.step != 0:
        _fail(name, f, "reset(rng) sets the step count to 0", f"step {s.step}")
    first = _run_estimator(f, np.random.default_rng(seed), observations, moves)
    for i, s in enumerate(first):
        if s.step != i + 1:
            _fail(name, f, "each update counts one observation", f"step {s.step} after {i + 1}")
        p = np.array(list(s.probability.values()), dtype=float)
        if not (np.all(np.isfinite(p)) and np.all((p >= 0) & (p <= 1 + 1e-12))):
            _fail(name, f, "summary probabilities lie in [0, 1]", f"{s.probability}")
        if not all(np.isfinite(v) for v in s.estimate.values()):
            _fail(name, f, "summary estimates are finite", f"{s.estimate}")
    again = _run_estimator(f, np.random.default_rng(seed), observations, moves)
    if not all(
        _same(a.estimate, b.estimate) and _same(a.probability, b.probability)
        for a, b in zip(first, again, strict=True)
    ):
        _fail(
            name,
            f,
            "reset(rng) discards the previous episode",
            "a second episode after reset differs from the first",
        )
    fresh = _run_estimator(make(), np.random.default_rng(seed), observations, moves)
    if not all(
        _same(a.estimate, b.estimate) and _same(a.probability, b.probability)
        for a, b in zip(first, fresh, strict=True)
    ):
        _fail(name, f, "equal seeds give equal beliefs", "two fresh estimators differ")


def check_observation_model(
    model: ObservationModel, observations: Sequence[Any], states: Any = None
) -> None:
    """Check an :class:`~activetouch.estimators.ObservationModel`.

    A discrete model (``n_states`` set) gives one finite log-likelihood per
    state, a subset of states gives the same numbers, and
    ``log_likelihood_table`` matches the per-observation values; a
    continuous one is evaluated at ``states`` (a mapping of ``(n,)`` arrays).
    """
    name = "check_observation_model"
    if not isinstance(model, ObservationModel):
        _fail(name, model, "is an ObservationModel subclass")
    for z in observations:
        ll = np.asarray(model.log_likelihood(z, states), dtype=float)
        n = model.n_states if model.n_states is not None else len(next(iter(states.values())))
        if ll.shape != (n,):
            _fail(name, model, "log_likelihood gives one value per state", f"shape {ll.shape}")
        if np.any(np.isnan(ll)) or np.any(ll == np.inf):
            _fail(name, model, "log-likelihoods are not NaN or +inf")
        if not np.array_equal(ll, np.asarray(model.log_likelihood(z, states), dtype=float)):
            _fail(name, model, "log_likelihood is deterministic")
        if model.n_states is not None:
            pick = np.arange(0, model.n_states, max(1, model.n_states // 7))
            sub = np.asarray(model.log_likelihood(z, pick), dtype=float)
            if not np.allclose(sub, ll[pick], rtol=1e-12, atol=1e-12):
                _fail(name, model, "a subset of states gives the same log-likelihoods")
    if model.n_states is not None:
        table = np.asarray(model.log_likelihood_table(np.stack(observations)), dtype=float)
        rows = np.stack([model.log_likelihood(z) for z in observations])
        if table.shape != rows.shape or not np.allclose(table, rows, rtol=1e-9, atol=1e-9):
            _fail(
                name,
                model,
                "log_likelihood_table matches log_likelihood row by row",
                f"table shape {table.shape}, rows {rows.shape}",
            )


def check_motion_model(
    model: MotionModel,
    state: dict[str, float],
    action: Move,
    seed: int = 0,
    samples: int = 20000,
) -> None:
    """Check a :class:`~activetouch.estimators.MotionModel` on copies of one state.

    ``move`` keeps the variables and shapes, leaves its input alone, is
    deterministic under a seed, and, where the model states
    ``transition_moments``, its samples have that mean and variance (within
    Monte Carlo error).
    """
    name = "check_motion_model"
    if not isinstance(model, MotionModel):
        _fail(name, model, "is a MotionModel subclass")
    states = {k: np.full(samples, float(v)) for k, v in state.items()}
    before = {k: v.copy() for k, v in states.items()}
    moved = model.move(states, action, np.random.default_rng(seed))
    if set(moved) != set(states) or any(np.shape(moved[k]) != (samples,) for k in states):
        _fail(name, model, "move keeps the state variables and their shapes")
    if not all(np.array_equal(states[k], before[k]) for k in states):
        _fail(name, model, "move leaves its input states unchanged")
    if not all(np.all(np.isfinite(moved[k])) for k in moved):
        _fail(name, model, "moved states are finite")
    again = model.move(before, action, np.random.default_rng(seed))
    if not all(np.array_equal(moved[k], again[k]) for k in moved):
        _fail(name, model, "move is deterministic under a seed")
    try:
        mean, variance = model.transition_moments(action)
    except NotImplementedError:
        return
    for k, d in mean.items():
        step = moved[k] - before[k]
        s = variance.get(k, 0.0)
        se = np.sqrt(max(s, 1e-300) / samples)
        if abs(step.mean() - d) > 6 * se + 1e-9:
            _fail(
                name,
                model,
                "samples have the stated mean displacement",
                f"{k}: {step.mean():.6g} against {d:.6g}",
            )
        if s > 0 and abs(step.var() / s - 1) > 0.1:
            _fail(
                name,
                model,
                "samples have the stated variance",
                f"{k}: {step.var():.6g} against {s:.6g}",
            )


def check_decision_maker(
    policy: DecisionMaker, states: Sequence[AgentState], seed: int = 0
) -> None:
    """Check a :class:`~activetouch.policies.DecisionMaker` on a sequence of agent states.

    Every decision is a :class:`~activetouch.actions.Move` or a
    :class:`~activetouch.actions.Decision` whose estimates name variables
    of the state, and the same seed gives the same actions after ``reset``.
    """
    name = "check_decision_maker"
    if not isinstance(policy, DecisionMaker):
        _fail(name, policy, "is a DecisionMaker subclass")

    def run() -> list[Action]:
        policy.reset(np.random.default_rng(seed))
        return [policy.decide(s) for s in states]

    first = run()
    for s, a in zip(states, first, strict=True):
        if not isinstance(a, Move | Decision):
            _fail(name, policy, "decide returns a Move or a Decision", repr(a))
        if isinstance(a, Decision) and not set(a.estimate) <= set(s.estimate):
            _fail(
                name, policy, "a decision reports variables of the state", f"{sorted(a.estimate)}"
            )
    if run() != first:
        _fail(name, policy, "reset(rng) with equal seeds gives equal actions")


def check_policy_family(family: PolicyFamily, context: PolicyContext) -> None:
    """Check a :class:`~activetouch.policies.PolicyFamily`: names, units, box and policies."""
    name = "check_policy_family"
    if not isinstance(family, PolicyFamily):
        _fail(name, family, "is a PolicyFamily subclass")
    lo, hi = (np.asarray(b, dtype=float) for b in family.bounds)
    d = len(family.names)
    if len(family.units) != d or lo.shape != (d,) or hi.shape != (d,):
        _fail(name, family, "names, units and bounds have one entry per parameter")
    if not np.all(lo < hi):
        _fail(name, family, "bounds have low < high")
    if family.threshold_index is not None:
        i = family.threshold_index
        if not (0 < lo[i] and hi[i] <= 1):
            _fail(name, family, "the threshold parameter's bounds lie in (0, 1]")
    corners = np.stack([lo, hi, (lo + hi) / 2])
    for theta in corners:
        if not isinstance(family.policy(theta, context), DecisionMaker):
            _fail(name, family, "policy(theta) is a DecisionMaker")
    if family.fast_path is not None:
        declared = family.fast_path
        if not (isinstance(declared, type) and issubclass(declared, DecisionMaker)):
            _fail(name, family, "fast_path is a DecisionMaker class or None", repr(declared))
        for theta in corners:
            if type(family.policy(theta, context)) is not family.fast_path:
                _fail(name, family, f"policy(theta) is the fast path's {family.fast_path.__name__}")
        if any(np.shape(p) != (3,) for p in family.engine_parameters(corners)):
            _fail(name, family, "engine_parameters gives one value of each parameter per row")


def check_world(world: World, moves: Sequence[Move], seed: int = 0) -> None:
    """Check a :class:`~activetouch.tasks.World`: reset, act, a finite true state, determinism."""
    name = "check_world"
    if not isinstance(world, World):
        _fail(name, world, "is a World subclass")

    def run() -> list[tuple[Any, dict]]:
        out = [(world.reset(np.random.default_rng(seed)), dict(world.true_state))]
        for m in moves:
            out.append((world.act(m), dict(world.true_state)))
        return out

    first = run()
    for _, truth in first:
        if not truth or not all(np.isfinite(float(v)) for v in truth.values()):
            _fail(name, world, "true_state is a dict of finite numbers", f"{truth}")
    again = run()
    for (z1, t1), (z2, t2) in zip(first, again, strict=True):
        if not (_same(np.asarray(z1, dtype=float), np.asarray(z2, dtype=float)) and t1 == t2):
            _fail(name, world, "reset(rng) with equal seeds replays the same episode")


def check_task(task: Task, seed: int = 0, samples: int = 3, parity_episodes: int = 0) -> None:
    """Check a :class:`~activetouch.tasks.task.Task`.

    Its parameters' names, units and box agree; ``config()`` is JSON and
    stable; an episode's return is a finite number; ``objective`` is
    deterministic under a seed; ``batch`` gives the numbers of one
    ``objective`` call per generator; a theta outside the box is refused.
    With ``parity_episodes``, a :attr:`~Task.vectorised` task's fast batch
    is compared with the generic loop on that many episodes (equal means
    within Monte Carlo error).
    """
    name = "check_task"
    if not isinstance(task, Task):
        _fail(name, task, "is a Task subclass")
    lo, hi = (np.asarray(b, dtype=float) for b in task.param_bounds)
    d = len(task.param_names)
    if len(task.param_units) != d or lo.shape != (d,) or hi.shape != (d,) or not np.all(lo < hi):
        _fail(name, task, "param_names, param_units and param_bounds agree and low < high")
    config = task.config()
    try:
        text = json.dumps(config, sort_keys=True)
    except TypeError as exc:
        _fail(name, task, "config() is JSON", str(exc))
    if json.dumps(task.config(), sort_keys=True) != text:
        _fail(name, task, "config() is stable")
    theta = (lo + hi) / 2
    r = task.episode_return(task.episode(theta, np.random.default_rng(seed)))
    if not (isinstance(r, float) and np.isfinite(r)):
        _fail(name, task, "an episode's return is a finite float", repr(r))
    a = task.objective(theta, np.random.default_rng(seed))
    if a != task.objective(theta, np.random.default_rng(seed)):
        _fail(name, task, "objective is deterministic under a seed")
    thetas = np.stack([lo + 0.25 * (hi - lo), theta])
    gens = [[np.random.default_rng([seed, i, s]) for s in range(samples)] for i in range(2)]
    out = np.asarray(task.batch(thetas, gens))
    if out.shape != (2, samples):
        _fail(name, task, "batch returns (candidates, samples)", f"shape {out.shape}")
    single = [
        [task.objective(t, np.random.default_rng([seed, i, s])) for s in range(samples)]
        for i, t in enumerate(thetas)
    ]
    if not np.allclose(out, single, rtol=1e-12, atol=1e-12):
        _fail(name, task, "batch gives the numbers of one objective call per generator")
    outside = hi + (hi - lo)
    try:
        task.objective(outside, np.random.default_rng(seed))
    except ValueError:
        pass
    else:
        _fail(name, task, "a theta outside the bounds is refused with ValueError")
    if parity_episodes and task.vectorised:
        gens = [[np.random.default_rng([seed, 7, s]) for s in range(parity_episodes)]]
        fast = np.asarray(task.batch(theta[None], gens))[0]
        gens = [[np.random.default_rng([seed, 8, s]) for s in range(parity_episodes)]]
        loop = Task.batch(task, theta[None], gens)[0]
        se = np.hypot(fast.std(ddof=1), loop.std(ddof=1)) / np.sqrt(parity_episodes)
        if abs(fast.mean() - loop.mean()) > 5 * se + 1e-12:
            _fail(
                name,
                task,
                "the fast path gives the generic loop's mean return",
                f"{fast.mean():.4g} against {loop.mean():.4g}",
            )


def check_optimiser(
    make: Callable[[Bounds, int], Optimiser], trials: int = 30, seed: int = 0
) -> None:
    """Check an :class:`~activetouch.search.Optimiser` on a noise-free concave quadratic.

    ``make(bounds, seed)`` builds one. Asked points have shape (n, d) and lie
    in the box; ``recommend`` has shape (d,) inside it; equal seeds ask
    equal points; after ``trials`` trials the recommendation beats the
    median of uniformly random points (it maximises).
    """
    name = "check_optimiser"
    bounds = Bounds([-1.0, 0.0], [1.0, 4.0])
    optimum = np.array([0.3, 1.0])

    def f(x: np.ndarray) -> np.ndarray:
        return -np.sum(((x - optimum) / (bounds.high - bounds.low)) ** 2, axis=-1)

    opt = make(bounds, seed)
    if not isinstance(opt, Optimiser):
        _fail(name, opt, "is an Optimiser subclass")
    twin = make(bounds, seed)
    for trial in range(trials):
        x = np.asarray(opt.ask())
        if x.ndim != 2 or x.shape[1] != 2:
            _fail(name, opt, "ask() returns an (n, d) array", f"shape {x.shape}")
        if np.any(x < bounds.low - 1e-9) or np.any(x > bounds.high + 1e-9):
            _fail(name, opt, "asked points lie inside the bounds", f"{x[0].tolist()}")
        if trial == 0 and not np.array_equal(x, np.asarray(twin.ask())):
            _fail(name, opt, "equal seeds ask equal points")
        opt.tell(x, f(x))
    rec = np.asarray(opt.recommend())
    if rec.shape != (2,) or np.any(rec < bounds.low - 1e-9) or np.any(rec > bounds.high + 1e-9):
        _fail(name, opt, "recommend() is one point (d,) inside the bounds", f"{rec}")
    rng = np.random.default_rng(seed)
    random_points = bounds.low + rng.random((1000, 2)) * (bounds.high - bounds.low)
    if f(rec) <= np.median(f(random_points)):
        _fail(
            name,
            opt,
            "the recommendation improves on random points (it maximises)",
            f"{f(rec):.3g} against a random median of {np.median(f(random_points)):.3g}",
        )
