"""Curvature and orientation perception: active focal policies on replayed taps (4.1, 4.2)."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs import GridAxis
from activetouch.data import TapDataset
from activetouch.estimators import (
    GaussianLikelihood,
    HistogramLikelihood,
    ObservationModel,
    StateEstimator,
    fit_likelihood_scale,
)
from activetouch.policies import ActiveFocal, DecisionMaker
from activetouch.policies.family import ActiveFocalFamily, PolicyContext, PolicyFamily
from activetouch.tasks.agents import AgentFactory, make_agent
from activetouch.tasks.benches import read_curvature_bench, read_orientation_bench
from activetouch.tasks.datasets import (
    TaskData,
    curvature_scene,
    orientation_scene,
    simulated_datasets,
)
from activetouch.tasks.episode import Episode, run_episode
from activetouch.tasks.focal_batch import EpisodeDraws, FocalBatch, FocalEngine
from activetouch.tasks.protocols import curvature_protocol, orientation_protocol
from activetouch.tasks.registry import TaskDefinition
from activetouch.tasks.replay import ReplayWorld, TabulatedLikelihood
from activetouch.tasks.reward import check_cost
from activetouch.tasks.task import Task, samples_per_candidate
from activetouch.tasks.threshold_curves import ThresholdCurves, episode_curves
from activetouch.tasks.world import World

EstimatorSpec = str | Callable[["FocalPerceptionTask"], StateEstimator]


@dataclass(frozen=True)
class Surface:
    """A brute-force objective surface (figures 4.2 and 4.13).

    Attributes
    ----------
    thresholds : ndarray, shape (T,)
    focal_points : ndarray, shape (F,)
        The grid, in policy units (probability, mm).
    mean : ndarray, shape (T, F)
        Mean return over ``samples`` episodes at each grid point.
    std : ndarray, shape (T, F)
        Standard deviation of the single-episode returns.
    samples : int
        Episodes per grid point.
    """

    thresholds: np.ndarray
    focal_points: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    samples: int

    def argmax(self) -> tuple[float, float, float]:
        """``(threshold, focal_point, mean return)`` of the best grid point."""
        i, j = np.unravel_index(np.argmax(self.mean), self.mean.shape)
        return float(self.thresholds[i]), float(self.focal_points[j]), float(self.mean[i, j])


class FocalPerceptionTask(Task):
    """Identify a "what" variable while locating a "where" variable, with an active focal policy.

    The agent is a histogram filter over a (where x what) grid with a
    histogram likelihood fitted on the training taps (features: per-tap mean
    pin displacement, appendix B); optionally its sharpness is calibrated on
    the validation taps (:func:`~activetouch.estimators.fit_likelihood_scale`).
    The world replays the test taps (section 4.3.2), unless another world
    is given (a :class:`~activetouch.tasks.rig_world.RigWorld` taps a real
    rig; no test taps are needed then). The policy is
    :class:`~activetouch.policies.ActiveFocal` with ``theta = (threshold,
    focal point)``, and the return is the negative Bayes risk ``-(c T + e)``
    of section 4.1.2. Another :class:`~activetouch.policies.family.PolicyFamily`
    may be given as ``policy``.

    Episodes run on the vectorised engine
    (:class:`~activetouch.tasks.focal_batch.FocalEngine`) only when the
    policy family and the estimator factory both declare that fast path and
    the world is the replay of the test taps; anything else runs the generic
    loop (:func:`~activetouch.tasks.run_episode`), with the same results.

    Parameters
    ----------
    data : TaskData
        Training, validation and test recordings; labels ``where`` (mm) and
        ``what`` (class values).
    where, what : str
        Label names of the two variables.
    spacing : float
        Width of the filter's "where" cells, mm (several recorded positions
        may share a cell).
    c : float
        Cost of one tap relative to one error, > 0.
    threshold_bounds, focal_bounds : (float, float)
        The box of policy parameters the search explores.
    max_steps : int
        Taps after which a decision is forced.
    bins : int
        Histogram bins per dimension.
    likelihood : {"histogram", "gaussian"} or ObservationModel
        The observation model: the BRL histogram likelihood, or independent
        Gaussians per cell with a pooled variance per dimension, or a
        discrete model of one's own with ``fit(features, state_index,
        n_states)``, ``log_likelihood_table(features)`` and a ``scale``
        (inverse temperature) attribute; it is fitted on the training taps
        and its table of the test taps drives the fast path like the
        built-in ones.
    likelihood_scale : float or "fit"
        Inverse temperature of the likelihood. 1 (the default) is the BRL
        histogram likelihood as published (a mean over dimensions); "fit"
        calibrates it on the validation taps so that single-tap posteriors
        are calibrated. Calibrated single taps make repeated taps at one
        place over-confident, and the BRL value gives objective surfaces much
        closer to the dissertation's, hence the default.
    estimator : str or callable
        The agent's state estimator, by a registered agent's name
        (:func:`~activetouch.tasks.agents.agent_names`: "histogram",
        "particle", "kalman" and any :func:`~activetouch.tasks.agents.register_agent`
        added): the grid filter above, or the continuous
        agents of appendix B (:class:`~activetouch.tasks.agents.ParticleAgent`,
        :class:`~activetouch.tasks.agents.KalmanAgent` with their defaults,
        whose neural observation model trains on first use and is cached on
        disk). A callable (or an
        :class:`~activetouch.tasks.agents.AgentFactory`) receives the task
        and returns a fresh :class:`~activetouch.estimators.StateEstimator`.
    quantise_moves : bool, optional
        Round the policy's moves to whole "where" cells, as the grid
        filter's deterministic shift needs; by default when the estimator
        factory declares ``grid_moves`` (a continuous filter moves its
        belief by any amount).
    where_range : (float, float), optional
        Range of the "where" variable for continuous agents, mm; the
        training positions' range by default.
    cache : path, optional
        Where continuous agents keep their trained models (see
        :func:`~activetouch.tasks.datasets.cache_dir`).
    workers : int
        Threads for the vectorised episodes.
    world : World, optional
        Where episodes run instead of the replay of ``data.test``; its
        observations are tap features. Episodes then take the generic loop.
    replay : {"nearest", "cell"}
        Which recorded test tap answers a tap at a position: the one at the
        nearest recorded position (the default, used for docs/results.md),
        or one drawn from all the class's recordings in that position's
        filter cell (:meth:`state_index`), so that repeated taps at one place
        see different recordings (:class:`~activetouch.tasks.replay.ReplayWorld`).
    policy : PolicyFamily, optional
        The policies searched over; by default
        :class:`~activetouch.policies.family.ActiveFocalFamily` over
        ``threshold_bounds`` x ``focal_bounds`` (which are then ignored
        otherwise).
    """

    what_period: float | None = None
    """Period of a "what" variable that is an angle (degrees); ``None`` for classes."""

    def __init__(
        self,
        data: TaskData,
        where: str,
        what: str,
        spacing: float,
        c: float,
        threshold_bounds: tuple[float, float],
        focal_bounds: tuple[float, float],
        max_steps: int = 50,
        bins: int = 20,
        likelihood: str | ObservationModel = "histogram",
        likelihood_scale: float | str = 1.0,
        estimator: EstimatorSpec = "histogram",
        quantise_moves: bool | None = None,
        where_range: tuple[float, float] | None = None,
        cache: str | os.PathLike | None = None,
        workers: int = 1,
        world: World | None = None,
        replay: str = "nearest",
        policy: PolicyFamily | None = None,
    ) -> None:
        self.c = check_cost(c)
        if replay not in ("nearest", "cell"):
            raise ValueError(f"replay must be 'nearest' or 'cell', got {replay!r}")
        self.replay = replay
        if policy is None:
            if not focal_bounds[0] < focal_bounds[1]:
                raise ValueError(f"focal point bounds need low < high, got {focal_bounds}")
            policy = ActiveFocalFamily(threshold_bounds, focal_bounds)
        elif not isinstance(policy, PolicyFamily):
            raise TypeError(f"policy must be a PolicyFamily, got {type(policy).__name__}")
        self.family = policy
        self.param_names = tuple(policy.names)
        self.param_units = tuple(policy.units)
        self.param_bounds = policy.bounds
        if int(max_steps) < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.max_steps = int(max_steps)
        self.where_name, self.what_name = where, what
        self.data = data
        self.workers = int(workers)
        self._estimator_spec = estimator
        self.agent = make_agent(estimator)
        """Builds each episode's estimator: ``agent(task) -> StateEstimator``."""
        grid_moves = isinstance(self.agent, AgentFactory) and self.agent.grid_moves
        self.quantise_moves = grid_moves if quantise_moves is None else bool(quantise_moves)
        self.cache = cache

        train = data.train
        self.what_axis = GridAxis(what, np.unique(train.label(what)).astype(float))
        positions = train.label(where).astype(float)
        cell = np.floor((positions - positions.min()) / spacing + 1e-6).astype(np.intp)
        empty = np.flatnonzero(np.bincount(cell) == 0)
        if empty.size:
            raise ValueError(
                f"the training taps leave {empty.size} {where} cell(s) of {spacing:g} mm empty, "
                f"from {positions.min() + empty[0] * spacing:g} mm: tap {spacing:g} mm apart"
            )
        centres = np.array([positions[cell == i].mean() for i in range(cell.max() + 1)])
        self.where_axis = GridAxis(where, centres)
        self.spacing = float(spacing)
        self._where_origin = float(positions.min())
        lo, hi = (positions.min(), positions.max()) if where_range is None else where_range
        if not lo < hi:
            raise ValueError(f"where_range needs low < high, got {where_range}")
        self.where_range = (float(lo), float(hi))

        model: Any  # fitted below: fit(features, state_index, n_cells), as the built-in models
        if isinstance(likelihood, ObservationModel):
            model = likelihood
        elif likelihood == "histogram":
            model = HistogramLikelihood(bins=bins)
        elif likelihood == "gaussian":
            model = GaussianLikelihood(pooled_variance=True)
        else:
            raise ValueError(
                "likelihood must be 'histogram', 'gaussian' or a discrete ObservationModel, "
                f"got {likelihood!r}"
            )
        self.likelihood = model.fit(self.features(train), self.state_index(train), self.n_cells)
        if likelihood_scale == "fit":
            if data.validation is None:
                raise ValueError("likelihood_scale='fit' needs validation taps (data.validation)")
            validation = self.likelihood.log_likelihood_table(self.features(data.validation))
            what_index = np.searchsorted(self.what_axis.values, data.validation.label(what))
            self.likelihood.scale = fit_likelihood_scale(
                validation, what_index, self.grid_shape, axis=1
            )
        elif isinstance(likelihood_scale, int | float) and likelihood_scale > 0:
            self.likelihood.scale = float(likelihood_scale)
        else:
            raise ValueError(f"likelihood_scale must be > 0 or 'fit', got {likelihood_scale!r}")
        if world is not None:
            self.world, self.table, self.observation_model = world, None, self.likelihood
            self.engine = None
            return
        test = data.test
        self.world = ReplayWorld(
            test.label(where),
            test.label(what),
            self.features(test),
            where,
            what,
            groups=self.state_index(test) // len(self.what_axis) if replay == "cell" else None,
        )
        self.table = self.likelihood.log_likelihood_table(self.world.features)
        self.observation_model = TabulatedLikelihood(self.likelihood, self.table)
        self.engine = FocalEngine(self.world, self.table, self.where_axis, self.what_axis)

    def __repr__(self) -> str:
        # stable across processes: the search layer's trial log records it to refuse a
        # resume against a different task
        lo, hi = self.param_bounds
        return (
            f"{type(self).__name__}(c={self.c:g}, estimator={self._estimator_name()!r}, "
            f"max_steps={self.max_steps}, bounds={lo.tolist()}..{hi.tolist()}, "
            f"likelihood={type(self.likelihood).__name__}(scale={self.likelihood.scale:.6g}), "
            f"data={self.data_digest()}"
            + ("" if self.replay == "nearest" else f", replay={self.replay!r}")
            + ("" if isinstance(self.world, ReplayWorld) else f", world={self.world!r}")
            + ("" if type(self.family) is ActiveFocalFamily else f", policy={self.family!r}")
            + ")"
        )

    def _estimator_name(self) -> str:
        spec = self._estimator_spec
        return spec if isinstance(spec, str) else getattr(spec, "__qualname__", type(spec).__name__)

    def config(self) -> dict:
        """The task's identity: its class, cost, estimator, policy family, likelihood and data."""
        return {
            "task": type(self).__name__,
            "c": self.c,
            "estimator": self._estimator_name(),
            "max_steps": self.max_steps,
            "policy": self.family.config(),
            "likelihood": type(self.likelihood).__name__,
            "likelihood_scale": float(self.likelihood.scale),
            "data": self.data_digest(),
            "replay": self.replay,
            "world": type(self.world).__name__,
        }

    def data_digest(self) -> str:
        """A short hash of the training and test taps (identifies the data a result used)."""
        h = hashlib.sha256()
        for ds in (self.data.train, self.data.test):
            if ds is not None:
                h.update(np.ascontiguousarray(ds.taps).tobytes())
        return h.hexdigest()[:12]

    # -- structure -----------------------------------------------------------
    @property
    def grid_shape(self) -> tuple[int, int]:
        """Shape of the filter's grid: (where cells, what classes)."""
        return len(self.where_axis), len(self.what_axis)

    @property
    def n_cells(self) -> int:
        """Number of grid cells."""
        return len(self.where_axis) * len(self.what_axis)

    @staticmethod
    def features(dataset: TapDataset) -> np.ndarray:
        """Observation features of every tap: mean pin displacement, shape (n, 2 * pins)."""
        return dataset.mean_displacement()

    def state_index(self, dataset: TapDataset) -> np.ndarray:
        """Flat (where, what) grid cell of every tap of a dataset."""
        pos = dataset.label(self.where_name).astype(float)
        cell = np.floor((pos - self._where_origin) / self.spacing + 1e-6).astype(np.intp)
        cell = np.clip(cell, 0, len(self.where_axis) - 1)
        k = np.searchsorted(self.what_axis.values, dataset.label(self.what_name))
        return cell * len(self.what_axis) + k

    # -- the agent -------------------------------------------------------------
    @property
    def policy_context(self) -> PolicyContext:
        """The task's variables as the policy family sees them."""
        return PolicyContext(
            self.where_name,
            self.what_name,
            self.max_steps,
            self.where_axis.spacing if self.quantise_moves else None,
            self.where_range,
        )

    def policy(self, theta: ArrayLike) -> DecisionMaker:
        """The family's decision maker of ``theta`` (for ActiveFocal: threshold, focal point mm)."""
        t = np.asarray(theta, dtype=float).reshape(-1)
        if t.shape != (len(self.param_names),):
            names = ", ".join(n.replace("_", " ") for n in self.param_names)
            raise ValueError(f"theta must be ({names}), got {theta!r}")
        return self.family.policy(self.check_thetas(t)[0], self.policy_context)

    def estimator(self) -> StateEstimator:
        """A fresh state estimator for one episode."""
        return self.agent(self)

    # -- episodes --------------------------------------------------------------
    def episode(self, theta: ArrayLike, rng: np.random.Generator) -> Episode:
        """One episode through the generic loop (:func:`~activetouch.tasks.run_episode`)."""
        return run_episode(
            self.world, self.estimator(), self.policy(theta), rng, self.max_steps, self.what_name
        )

    def episode_return(self, episode: Episode) -> float:
        """Negative Bayes risk ``-(c T + e)`` of an episode."""
        return episode.bayes_risk_return(self.c)

    def run_batch(
        self,
        thetas: ArrayLike,
        rng: np.random.Generator | None = None,
        draws: EpisodeDraws | None = None,
    ) -> FocalBatch:
        """One vectorised histogram-filter episode per row of ``thetas`` (n, d).

        The episodes' randomness comes from ``rng`` or is given as ``draws``
        (see :class:`~activetouch.tasks.focal_batch.FocalEngine`). Only for a
        task whose :attr:`vectorised` is true.
        """
        if not self.vectorised or self.engine is None:
            raise ValueError(
                f"{type(self).__name__} with {self.family!r} and estimator "
                f"{self._estimator_name()!r} has no vectorised engine: use returns() or batch()"
            )
        t = self.check_thetas(thetas)
        thresholds, focal_points = self.family.engine_parameters(t)
        return self.engine.run(thresholds, focal_points, rng, self.max_steps, self.workers, draws)

    def returns(self, thetas: ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """Return of one episode per row of ``thetas`` (n, d), vectorised when possible."""
        if self.vectorised:
            return self.run_batch(thetas, rng).returns(self.c)
        return super().returns(thetas, rng)

    def curves(
        self, thetas: ArrayLike, rngs: list[np.random.Generator]
    ) -> tuple[ThresholdCurves, np.ndarray]:
        """One recorded episode per ``rngs[i]``: its threshold curve and its own return.

        See :func:`~activetouch.tasks.threshold_curves.episode_curves`; the
        episodes are those of :meth:`batch` with the same generators.
        """
        return episode_curves(self, thetas, rngs)

    @property
    def vectorised(self) -> bool:
        """Whether episodes run on the vectorised engine.

        True when the policy family and the estimator factory both declare
        the fast path, moves are whole cells, the world is the replay of the
        test taps, and :meth:`policy` is the family's (a subclass that
        overrides it runs the generic loop, so its policy is the one used).
        """
        return (
            self.engine is not None
            and self.family.fast_path is ActiveFocal
            and isinstance(self.agent, AgentFactory)
            and self.agent.fast_path
            and self.quantise_moves
            and type(self).policy is FocalPerceptionTask.policy
        )

    def batch(self, thetas: ArrayLike, rngs: list[list[np.random.Generator]]) -> np.ndarray:
        """Returns of ``samples`` episodes per candidate; ``rngs[i][s]`` drives each episode.

        On the fast path all episodes of all candidates run in one
        vectorised call, each episode's randomness from its own generator
        (the draws the generic loop would make), so the numbers do not depend
        on how candidates are grouped or which process runs them.
        """
        if not self.vectorised:
            return super().batch(thetas, rngs)
        t = self.check_thetas(thetas)
        samples = samples_per_candidate(rngs, len(t))
        gens = [g for row in rngs for g in row]
        draws = EpisodeDraws.per_episode(self.world, gens, self.max_steps)
        out = self.run_batch(np.repeat(t, samples, axis=0), draws=draws).returns(self.c)
        return out.reshape(len(t), samples)

    def surface(
        self,
        thresholds: ArrayLike,
        focal_points: ArrayLike,
        samples: int,
        rng: np.random.Generator,
        chunk: int = 20000,
    ) -> Surface:
        """Mean and spread of the return over a grid of policies (brute force, vectorised).

        The episodes' randomness is drawn from ``rng`` ``chunk`` episodes at
        a time (so the numbers depend on ``chunk``); on the fast path all of
        them then run in one call of the engine.
        """
        thr = np.asarray(thresholds, dtype=float)
        foc = np.asarray(focal_points, dtype=float)
        if samples < 1:
            raise ValueError("samples must be >= 1")
        grid = np.stack(np.meshgrid(thr, foc, indexing="ij"), axis=-1).reshape(-1, 2)
        thetas = np.repeat(grid, samples, axis=0)
        starts = range(0, len(thetas), chunk)
        if self.vectorised and self.engine is not None:
            world = self.engine.world
            sizes = [min(chunk, len(thetas) - i) for i in starts]
            draws = EpisodeDraws.concatenate(
                [EpisodeDraws.sample(world, m, self.max_steps, rng) for m in sizes]
            )
            flat = self.run_batch(thetas, draws=draws).returns(self.c)
        else:
            flat = np.concatenate([self.returns(thetas[i : i + chunk], rng) for i in starts])
        r = flat.reshape(thr.size, foc.size, samples)
        return Surface(thr, foc, r.mean(axis=2), r.std(axis=2), samples)


def _simulated_unless_given(
    task: str, data: TaskData | None, seed: int, cache: Any, options: dict
) -> TaskData:
    """The given data, or the task's simulated TacTip data (validation taps only if needed)."""
    if data is not None:
        return data
    return simulated_datasets(
        task, seed, cache, validation=options.get("likelihood_scale") == "fit"
    )


class CurvatureTask(FocalPerceptionTask):
    """Cylinder identification with an active focal policy (dissertation section 4.1).

    Five cylinders (diameters 30-70 mm); the sensor taps across each axis
    over a 40 mm range, positions in the dissertation's frame (-40 to 0 mm,
    axis at -20 mm); the filter's grid is 100 positions of 0.4 mm x 5
    cylinders. ``theta = (decision threshold, focal point mm)``.

    Parameters
    ----------
    c : float
        Decision-time cost (the dissertation uses 1, 0.1, 0.01, 0.001).
    data : TaskData, optional
        Recorded data; simulated TacTip data (cached) by default.
    seed : int
        Seed of the simulated data.
    cache : path, optional
        Cache directory for the simulated data (and the continuous agents' models).
    **options
        Passed to :class:`FocalPerceptionTask` (``max_steps``, ``bins``,
        ``threshold_bounds``, ``focal_bounds``, ``estimator``, ``workers``).
        The continuous agents see positions over -40 to 0 mm.

    Examples
    --------
    >>> task = CurvatureTask(c=0.1)
    >>> task.grid_shape
    (100, 5)
    >>> bool(task.objective([0.35, -20.0], np.random.default_rng(0)) <= -0.1)
    True
    """

    def __init__(
        self,
        c: float = 0.1,
        data: TaskData | None = None,
        seed: int = 0,
        cache: str | os.PathLike | None = None,
        **options: Any,
    ) -> None:
        options.setdefault("threshold_bounds", (0.01, 0.999))
        options.setdefault("focal_bounds", (-40.0, 0.0))
        data = _simulated_unless_given("curvature", data, seed, cache, options)
        options.setdefault("where_range", (-40.0, 0.0))
        super().__init__(data, "position", "object", 0.4, c, cache=cache, **options)


class OrientationTask(FocalPerceptionTask):
    """Edge-angle estimation with an active focal policy (dissertation section 4.2).

    A 54 mm disk; 36 tangent-angle classes at 10 degrees; the sensor taps
    across the edge over 20 mm (positions 0-19.5 mm, edge at 10 mm, the disk
    below 10); the grid is 40 positions of 0.5 mm x 36 angles. For the
    continuous agents the angle is periodic over 0-360 degrees.

    Parameters
    ----------
    c : float
        Decision-time cost.
    data : TaskData, optional
        Recorded data; simulated TacTip data (cached) by default.
    seed : int
        Seed of the simulated data.
    cache : path, optional
        Cache directory for the simulated data (and the continuous agents' models).
    **options
        Passed to :class:`FocalPerceptionTask`; the dissertation restricts
        ``threshold_bounds`` to above 0.7 for its experiments.
    """

    what_period = 360.0

    def __init__(
        self,
        c: float = 0.1,
        data: TaskData | None = None,
        seed: int = 0,
        cache: str | os.PathLike | None = None,
        **options: Any,
    ) -> None:
        options.setdefault("threshold_bounds", (0.01, 0.999))
        options.setdefault("focal_bounds", (0.0, 19.5))
        data = _simulated_unless_given("orientation", data, seed, cache, options)
        super().__init__(data, "position", "angle", 0.5, c, cache=cache, **options)


CURVATURE = TaskDefinition(
    "curvature",
    CurvatureTask,
    "identify one of five cylinders while locating its axis (section 4.1)",
    scene=curvature_scene,
    protocol=curvature_protocol,
    labels=("position", "object"),
    bench="curvature",
    bench_schema=read_curvature_bench,
)
ORIENTATION = TaskDefinition(
    "orientation",
    OrientationTask,
    "estimate a disk edge's angle while locating the edge (section 4.2)",
    scene=orientation_scene,
    protocol=orientation_protocol,
    labels=("position", "angle"),
    bench="orientation",
    bench_schema=read_orientation_bench,
)
DEFINITIONS = (CURVATURE, ORIENTATION)
"""The task definitions of this module, which the registry loads."""
