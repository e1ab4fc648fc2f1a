"""Continuous agents for the focal perception tasks: particle and Kalman filters (appendix B).

A :class:`~activetouch.tasks.perception.FocalPerceptionTask` runs a
histogram filter by default. The agents here give it the continuous
alternatives of dissertation appendix B instead: a state space built from
the task (:func:`state_space`), the B.2 / B.3 motion models
(:func:`motion_model`), and a :class:`~activetouch.estimators.NeuralGaussianLikelihood`
trained on the task's training taps (:func:`train_likelihood`, cached on
disk beside the datasets so that it trains once). An agent is a callable
``agent(task) -> StateEstimator``, which is what the task's ``estimator=``
option takes; ``estimator="histogram"``, ``"particle"`` and ``"kalman"`` are
:class:`HistogramAgent`, :class:`ParticleAgent` and :class:`KalmanAgent`
with their defaults. An :class:`AgentFactory` declares what a task's fast
engine may rely on; a plain callable declares nothing and runs on the
generic loop.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import weakref
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from activetouch.beliefs import ContinuousVariable, DiscreteVariable, GridAxis, StateSpace
from activetouch.data import TapDataset
from activetouch.estimators import (
    AngleRandomWalk,
    CompositeMotion,
    HistogramFilter,
    KalmanFilter,
    MotionModel,
    ObservationModel,
    ParticleFilter,
    StateEstimator,
    Translation,
)
from activetouch.tasks.datasets import TaskData, cache_dir

if TYPE_CHECKING:
    from activetouch.estimators.neural import NeuralGaussianLikelihood


class FocalPerceptionTask(Protocol):
    """What an agent reads from a focal perception task (see :mod:`activetouch.tasks.perception`).

    Written as a protocol so that the agents do not import the task module
    (which builds tasks from agents).
    """

    data: TaskData
    where_name: str
    what_name: str
    where_axis: GridAxis
    what_axis: GridAxis
    where_range: tuple[float, float]
    spacing: float
    what_period: float | None
    cache: str | os.PathLike | Path | None

    @property
    def observation_model(self) -> ObservationModel: ...

    def features(self, dataset: TapDataset) -> np.ndarray: ...


class AgentFactory(ABC):
    """Builds each episode's state estimator for a task: ``agent(task) -> StateEstimator``.

    Attributes
    ----------
    fast_path : bool
        Whether the estimator is the task's histogram filter over its
        (where, what) grid with the task's tabulated observation model and a
        deterministic shift, which the vectorised engine reproduces.
    grid_moves : bool
        Whether the estimator can only shift its belief by whole grid cells
        (the task then rounds the policy's moves to cells).
    """

    fast_path: bool = False
    grid_moves: bool = False

    @abstractmethod
    def __call__(self, task: FocalPerceptionTask) -> StateEstimator:
        """A fresh estimator for one episode of ``task``."""


class HistogramAgent(AgentFactory):
    """The BRL histogram filter over the task's (where, what) grid (Table 3.2).

    Its observation model is the task's (``task.observation_model``: the
    fitted discrete model, tabulated for the replayed taps); its motion
    model the deterministic :class:`~activetouch.estimators.Translation`.
    """

    fast_path = True
    grid_moves = True

    def __call__(self, task: FocalPerceptionTask) -> HistogramFilter:
        return HistogramFilter((task.where_axis, task.what_axis), task.observation_model)

    def __repr__(self) -> str:
        return "HistogramAgent()"


_MODEL_VERSION = 1  # bump when training changes in a way the configuration does not show


def state_space(task: FocalPerceptionTask) -> StateSpace:
    """The task's state as continuous variables: ``(what, where)``.

    The "where" variable is continuous over the task's ``where_range`` (mm)
    with the grid's cell width as resolution; the "what" variable is
    discrete (the cylinders, B.2) or, for a task with a ``what_period``,
    periodic over ``[0, period)`` with the grid's class spacing as resolution
    (the edge angle, B.3). The resolutions make a decision threshold mean
    what it means on the grid: the posterior mass of one cell's width.

    Examples
    --------
    >>> from activetouch.tasks.perception import CurvatureTask
    >>> state_space(CurvatureTask())
    StateSpace(object[0.0, 1.0, 2.0, 3.0, 4.0] x position[-40, 0])
    """
    where = ContinuousVariable(task.where_name, *task.where_range, resolution=task.spacing)
    if task.what_period is None:
        what = DiscreteVariable(task.what_name, task.what_axis.values)
    else:
        what = ContinuousVariable(
            task.what_name, 0.0, task.what_period, task.what_axis.spacing, periodic=True
        )
    return StateSpace([what, where])


def motion_model(task: FocalPerceptionTask) -> MotionModel:
    """The appendix B motion model of the task.

    A task with classes (B.2): a translation of the position with noise of
    standard deviation ``0.01 |Δx|`` mm. A task with a periodic "what" (B.3):
    translation noise ``0.01 (|Δx| + 1)`` mm, and the angle a random walk of
    ``0.5 (|Δx| + 1)`` degrees, modulo the period.
    """
    if task.what_period is None:
        return Translation(task.where_name, noise_scale=0.01)
    return CompositeMotion(
        Translation(task.where_name, noise_scale=0.01, noise_offset=1.0),
        AngleRandomWalk(task.what_name, task.where_name, 0.5, 1.0, task.what_period),
    )


@dataclass(frozen=True)
class NeuralConfig:
    """How the neural observation model of a task is trained (appendix B.2).

    Parameters
    ----------
    hidden_sizes : tuple of int, optional
        Candidate hidden-layer sizes, chosen on the held-out taps; by default
        the dissertation's choice only: 50 for classes (the 6-50-254 network
        of B.2), 100 for an angle (3-100-254, B.3).
    ordinal : bool
        Also give discrete classes their rank as an input (B.2's hindsight).
    validation_fraction : float
        Share of the training taps held out for early stopping and the
        choice of size; the winner is retrained on all of them.
    max_iterations, check_every, patience : int
        L-BFGS budget and early stopping, see
        :class:`~activetouch.estimators.NeuralGaussianLikelihood`.
    seed : int
        Seeds the split and the initial weights.
    """

    hidden_sizes: tuple[int, ...] | None = None
    ordinal: bool = False
    validation_fraction: float = 0.2
    max_iterations: int = 2000
    check_every: int = 10
    patience: int = 30
    seed: int = 0

    def resolved(self, task: FocalPerceptionTask) -> NeuralConfig:
        """This configuration with the task's default hidden sizes filled in."""
        if self.hidden_sizes is not None:
            return dataclasses.replace(self, hidden_sizes=tuple(int(h) for h in self.hidden_sizes))
        return dataclasses.replace(self, hidden_sizes=(50,) if task.what_period is None else (100,))


def _training_set(task: FocalPerceptionTask) -> tuple[dict[str, np.ndarray], np.ndarray]:
    train = task.data.train
    states = {
        task.where_name: train.label(task.where_name).astype(float),
        task.what_name: train.label(task.what_name).astype(float),
    }
    # a task whose taps carry values the model does not predict (EdgeTask's predicted depth)
    # names the ones it does
    return states, getattr(task, "modelled_features", task.features)(train)


def train_likelihood(
    task: FocalPerceptionTask, config: NeuralConfig | None = None
) -> NeuralGaussianLikelihood:
    """The task's neural observation model, trained on its training taps or loaded from disk.

    The model maps a state to the mean of the task's features (per-tap mean
    pin displacements) and is trained as B.2 describes (see
    :class:`NeuralConfig`). It is saved under the task's cache directory
    (``task.cache``, else ``$ACTIVETOUCH_CACHE``, else
    ``~/.cache/activetouch``) with a name that encodes the training taps,
    the state space and the configuration, so any change retrains it and
    an unchanged task loads it. A file that cannot be read is retrained,
    never trusted.

    Parameters
    ----------
    task : FocalPerceptionTask
        Supplies the training taps, labels and state space.
    config : NeuralConfig, optional
        Training options (the defaults when omitted).

    Returns
    -------
    NeuralGaussianLikelihood
        Its ``variance`` is B.2's 1; agents set their own.
    """
    from activetouch.estimators import NeuralGaussianLikelihood

    config = (config or NeuralConfig()).resolved(task)
    space = state_space(task)
    states, features = _training_set(task)
    digest = hashlib.sha256()
    for a in (features, states[task.where_name], states[task.what_name]):
        digest.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = {"config": dataclasses.asdict(config), "space": repr(space), "v": _MODEL_VERSION}
    digest.update(json.dumps(key, sort_keys=True).encode())
    directory = cache_dir(task.cache)
    path = directory / f"{type(task).__name__.lower()}-neural-{digest.hexdigest()[:12]}.pt"
    if path.is_file():
        try:
            return NeuralGaussianLikelihood.load(path, space=space)
        except ValueError:
            path.unlink()
    model = NeuralGaussianLikelihood(
        space,
        ordinal=[task.what_name] if config.ordinal and task.what_period is None else (),
        hidden_sizes=config.hidden_sizes,
        validation_fraction=config.validation_fraction,
        max_iterations=config.max_iterations,
        check_every=config.check_every,
        patience=config.patience,
    )
    model.fit(states, features, np.random.default_rng(config.seed))
    directory.mkdir(parents=True, exist_ok=True)
    # written under a temporary name and renamed: a concurrent reader never sees half a file
    partial = path.with_suffix(f".{os.getpid()}.tmp")
    model.save(partial)
    os.replace(partial, path)
    return model


class NeuralAgent(AgentFactory):
    """What the particle and Kalman agents share: a trained model per task, and its variance.

    Parameters
    ----------
    variance : float or "validation"
        Variance of the model's isotropic Gaussian on normalised outputs.
        ``"validation"`` (the default) sets it to the held-out mean squared
        error, the maximum-likelihood value; 1 is B.2 as published, which
        on the simulated TacTip's taps is 90-165 times too broad (their
        noise is far smaller than their range).
    training : NeuralConfig, optional
        How the model is trained.
    """

    def __init__(self, variance: float | str = "validation", training: NeuralConfig | None = None):
        if variance != "validation" and not (
            isinstance(variance, int | float) and np.isfinite(variance) and variance > 0
        ):
            raise ValueError(f"variance must be > 0 or 'validation', got {variance!r}")
        self.training = training or NeuralConfig()
        if variance == "validation" and self.training.validation_fraction == 0:
            raise ValueError("variance='validation' needs a training validation_fraction > 0")
        self.variance = variance
        self._models: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def likelihood(self, task: FocalPerceptionTask) -> NeuralGaussianLikelihood:
        """The task's trained model with this agent's variance (trained or loaded once per task)."""
        model = self._models.get(task)
        if model is None:
            model = train_likelihood(task, self.training)
            if self.variance == "validation":
                model.variance = model.validation_losses[model.hidden_size]
            else:
                model.variance = float(self.variance)
            self._models[task] = model
        return model


class ParticleAgent(NeuralAgent):
    """A particle filter over the task's continuous state (appendix B, Table B.1).

    ``agent(task)`` returns a fresh :class:`~activetouch.estimators.ParticleFilter`
    over :func:`state_space` with :func:`motion_model` and the task's neural
    model (:meth:`likelihood`, trained on first use).

    Parameters
    ----------
    n_particles : int
        Particles per step (500 in appendix B).
    respawn : float
        Fraction respawned uniformly at every resampling (10%).
    initial_particles : int
        Prior particles weighed by the first tap (500 in appendix B). One
        tap of the simulated TacTip pins the position down to a few
        hundredths of a millimetre, far finer than 500 particles spread
        over five cylinders x 40 mm (0.4 mm apart) can resolve: the first
        posterior then rests on whichever few particles happen to lie
        nearest, often of the wrong class. 20,000 prior particles cost one
        larger likelihood evaluation per episode.
    variance, training
        See :class:`NeuralAgent`.

    Examples
    --------
    >>> from activetouch.tasks.perception import CurvatureTask
    >>> fast = NeuralConfig(hidden_sizes=(8,), max_iterations=30)
    >>> task = CurvatureTask(estimator=ParticleAgent(training=fast))
    >>> f = task.estimator()
    >>> type(f).__name__, f.n_particles, f.space.names
    ('ParticleFilter', 500, ('object', 'position'))
    """

    def __init__(
        self,
        n_particles: int = 500,
        respawn: float = 0.1,
        initial_particles: int = 20000,
        variance: float | str = "validation",
        training: NeuralConfig | None = None,
    ) -> None:
        super().__init__(variance, training)
        self.n_particles = int(n_particles)
        self.respawn = float(respawn)
        self.initial_particles = int(initial_particles)

    def __call__(self, task: FocalPerceptionTask) -> ParticleFilter:
        return ParticleFilter(
            state_space(task),
            self.likelihood(task),
            motion_model(task),
            n_particles=self.n_particles,
            respawn=self.respawn,
            initial_particles=self.initial_particles,
        )


class KalmanAgent(NeuralAgent):
    """A bank of unscented Kalman filters over the task's continuous state (section 3.2).

    ``agent(task)`` returns a fresh :class:`~activetouch.estimators.KalmanFilter`
    with the task's neural model as measurement function. A Kalman filter
    tracks, it does not search, so each continuous variable's range is split
    into ``segments`` (a Gaussian-sum filter): one filter per class and
    segment for the cylinders, one per angle segment and position segment
    for the edge.

    Parameters
    ----------
    segments : int or mapping of str to int, optional
        Segments per continuous variable; by default "where" segments four
        grid cells wide (25 of 1.6 mm over the cylinders' 40 mm, 10 of about
        2 mm over the edge's 19.5 mm) and, for an angle, one per class (36 of
        10 degrees). Every tap evaluates the 254-value observation model at
        each filter's sigma points and updates the whole bank in information
        form (a small solve per filter, not a 254 x 254 inverse): about
        10 ms for the cylinders' 125 filters and 35 ms for the edge's 360 on
        two busy cores, against 6 s and 15 s with filterpy's update
        (``benchmarks/kalman.py``).
    variance, training
        See :class:`NeuralAgent`.
    """

    def __init__(
        self,
        segments: int | dict[str, int] | None = None,
        variance: float | str = "validation",
        training: NeuralConfig | None = None,
    ) -> None:
        super().__init__(variance, training)
        self.segments = segments

    def __call__(self, task: FocalPerceptionTask) -> KalmanFilter:
        segments = self.segments
        if segments is None:
            lo, hi = task.where_range
            segments = {task.where_name: max(1, round((hi - lo) / (4 * task.spacing)))}
            if task.what_period is not None:
                segments[task.what_name] = len(task.what_axis)
        return KalmanFilter(
            state_space(task), self.likelihood(task), motion_model(task), segments=segments
        )


AgentSpec = str | Callable[[FocalPerceptionTask], StateEstimator]
"""A task's ``estimator=`` option: a registered agent's name, or ``agent(task) -> estimator``."""

_AGENTS: dict[str, Callable[[], AgentFactory]] = {
    "histogram": HistogramAgent,
    "particle": ParticleAgent,
    "kalman": KalmanAgent,
}


def register_agent(name: str, make: Callable[[], AgentFactory], replace: bool = False) -> None:
    """Register an agent under ``name``, so that tasks accept ``estimator=name``.

    ``make()`` builds the agent with its defaults. Registering a taken name
    raises ``ValueError`` unless ``replace`` is true.

    Examples
    --------
    >>> register_agent("wide particle", lambda: ParticleAgent(n_particles=2000))
    >>> "wide particle" in agent_names()
    True
    >>> type(make_agent("wide particle")).__name__
    'ParticleAgent'
    >>> unregister_agent("wide particle")
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"an agent's name must be a non-empty string, got {name!r}")
    if name in _AGENTS and not replace:
        raise ValueError(f"an agent named {name!r} is already registered")
    _AGENTS[name] = make


def unregister_agent(name: str) -> None:
    """Remove a registered agent (``KeyError`` if there is none of that name)."""
    del _AGENTS[name]


def agent_names() -> tuple[str, ...]:
    """The names a task's ``estimator=`` option accepts, in registration order."""
    return tuple(_AGENTS)


def make_agent(
    spec: AgentSpec,
    defaults: dict[str, Callable[[FocalPerceptionTask], StateEstimator]] | None = None,
) -> Callable[[FocalPerceptionTask], StateEstimator]:
    """The agent of a task's ``estimator=`` option.

    A callable is returned as it is; a name is looked up first in
    ``defaults`` (a task's own configured agents, e.g. the one that trains
    its model) and then in the registry.

    Raises
    ------
    ValueError
        For a name that is neither registered nor in ``defaults``.

    Examples
    --------
    >>> make_agent("histogram")
    HistogramAgent()
    >>> make_agent("grid")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: estimator must be one of ('histogram', 'particle', 'kalman') or a callable, ...
    """
    if callable(spec):
        return spec
    if defaults is not None and spec in defaults:
        return defaults[spec]
    if isinstance(spec, str) and spec in _AGENTS:
        return _AGENTS[spec]()
    names = tuple(dict.fromkeys((*(defaults or {}), *_AGENTS)))
    raise ValueError(f"estimator must be one of {names} or a callable, got {spec!r}")
