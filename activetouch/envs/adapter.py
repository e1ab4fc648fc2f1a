"""What an environment reads from a task: the one place that knows the tasks' attributes.

The environments never touch a task directly; they read a :class:`FocalTaskView`
or a :class:`ContourTaskView`. A perception task is anything with the
attributes of :class:`FocalTask` (curvature, orientation, the real edge);
only the ``of`` constructors here read them.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from activetouch.beliefs import GridAxis
from activetouch.data import TapDataset
from activetouch.estimators import StateEstimator
from activetouch.tasks.contour import ContourTask, ContourWorld
from activetouch.tasks.datasets import TaskData
from activetouch.tasks.replay import ReplayWorld
from activetouch.tasks.world import World

EstimatorFactory = Callable[[Any], StateEstimator]
"""Builds one episode's estimator from the task: ``f(task) -> StateEstimator``."""

DecisionRule = Callable[[float, Mapping[str, float]], bool]
"""Scores a decision: ``rule(decided "what" value, true state) -> correct``."""


class FocalTask(Protocol):
    """What :meth:`FocalTaskView.of` reads from a perception task.

    :class:`~activetouch.tasks.perception.FocalPerceptionTask` and
    :class:`~activetouch.tasks.edge.EdgeTask` have these attributes. A task
    whose decisions are not scored by exact equality with the true "what"
    value also has ``decision_correct(decision, true_state) -> bool`` (a
    :data:`DecisionRule`; the edge task scores 10-degree classes).
    """

    # read-only properties, so that a task's narrower types (a PoseReplayWorld) conform
    @property
    def world(self) -> World:
        """Where the episodes run."""
        ...

    @property
    def agent(self) -> Callable[[Any], StateEstimator]:
        """Builds an episode's estimator: ``agent(task)``."""
        ...

    @property
    def where_axis(self) -> GridAxis:
        """The "where" cells (mm)."""
        ...

    @property
    def what_axis(self) -> GridAxis:
        """The "what" classes."""
        ...

    @property
    def where_range(self) -> tuple[float, float]:
        """Range of the "where" variable, mm."""
        ...

    @property
    def what_period(self) -> float | None:
        """Period of an angular "what" (degrees), else ``None``."""
        ...

    @property
    def max_steps(self) -> int:
        """Taps after which the decision is forced."""
        ...

    @property
    def c(self) -> float:
        """Cost of one tap relative to one error."""
        ...

    @property
    def data(self) -> TaskData:
        """The training and test taps."""
        ...

    @property
    def table(self) -> np.ndarray | None:
        """Log-likelihoods of the replayed taps (read when vectorised)."""
        ...

    @property
    def vectorised(self) -> bool:
        """Whether the task's own batches run the vectorised engine."""
        ...

    def features(self, dataset: TapDataset) -> np.ndarray:
        """The features of the task's training or test taps."""
        ...


_FOCAL_TASK = (
    "world", "agent", "where_axis", "what_axis", "where_range", "what_period", "max_steps",
    "c", "data", "table", "vectorised", "features",
)  # fmt: skip


def exact_decision(what: str) -> DecisionRule:
    """The default :data:`DecisionRule`: the decision equals the true ``what`` value.

    Examples
    --------
    >>> rule = exact_decision("object")
    >>> rule(3.0, {"object": 3.0}), rule(2.0, {"object": 3.0})
    (True, False)
    """

    def rule(decision: float, true_state: Mapping[str, float]) -> bool:
        return bool(abs(decision - true_state[what]) < 1e-9)

    return rule


@dataclass(frozen=True)
class FocalTaskView:
    """A perception task as an environment sees it (curvature, orientation).

    Attributes
    ----------
    task : FocalTask
        The task itself (handed to estimator factories).
    world : World
        Where the episodes run; its observations are tap features. A shallow
        copy of the task's, so that several environments over one task keep
        their own true states.
    estimator : callable
        ``estimator() -> StateEstimator``: a fresh estimator for one episode.
    where, what : GridAxis
        The "where" axis (moves are whole cells of its spacing, mm) and the
        decided "what" variable's classes.
    where_range : (float, float)
        Range of the "where" variable, mm.
    what_period : float or None
        Period of an angular "what" variable (degrees).
    max_steps : int
        Taps after which the decision is forced.
    c : float
        Cost of one tap relative to one error.
    feature_shape : tuple of int
        Shape of one tap's features.
    replay : ReplayWorld or None
        The replayed test taps, when the world is a replay.
    table : ndarray or None, shape (n_taps, n_where * n_what)
        Log-likelihood of every replayed tap under every grid cell, when
        the task's estimator is its histogram filter over a replay.
    correct : DecisionRule
        Whether a decision is right: the task's ``decision_correct``, else
        :func:`exact_decision` of the "what" variable.
    """

    task: FocalTask
    world: World
    estimator: Callable[[], StateEstimator]
    where: GridAxis
    what: GridAxis
    where_range: tuple[float, float]
    what_period: float | None
    max_steps: int
    c: float
    feature_shape: tuple[int, ...]
    replay: ReplayWorld | None
    table: np.ndarray | None
    correct: DecisionRule

    @classmethod
    def of(cls, task: FocalTask, estimator: EstimatorFactory | None = None) -> FocalTaskView:
        """The view of a perception task, optionally with another estimator factory."""
        missing = [name for name in _FOCAL_TASK if not hasattr(task, name)]
        if missing:
            raise TypeError(
                f"{type(task).__name__} is not a perception task (FocalTask): "
                f"it lacks {', '.join(missing)}"
            )
        factory = task.agent if estimator is None else estimator
        replay = task.world if isinstance(task.world, ReplayWorld) else None
        vectorised = estimator is None and task.vectorised
        return cls(
            task=task,
            world=copy.copy(task.world),
            estimator=lambda: factory(task),
            where=task.where_axis,
            what=task.what_axis,
            where_range=task.where_range,
            what_period=task.what_period,
            max_steps=task.max_steps,
            c=task.c,
            feature_shape=_feature_shape(task),
            replay=replay,
            table=task.table if vectorised else None,
            correct=getattr(task, "decision_correct", None) or exact_decision(task.what_axis.name),
        )


def _feature_shape(task: FocalTask) -> tuple[int, ...]:
    return tuple(task.features(task.data.train).shape[1:])


@dataclass(frozen=True)
class ContourTaskView:
    """The contour-following task as an environment sees it (Table 4.1).

    Attributes
    ----------
    task : ContourTask
        The task itself.
    world : ContourWorld
        The disk-edge replay (a shallow copy of the task's).
    estimator : callable
        ``estimator() -> StateEstimator`` over (radial position mm, angle deg).
    where, what : GridAxis
        Radial position (moves are whole cells) and tangent angle.
    weights : (float, float, float)
        ``(a, b, g)`` of eq. 4.1: per tap, per mm of correction, per mm of
        tracking error.
    iterations, max_corrections : int
        Prediction/correction iterations per episode; taps per correction sequence.
    step : float
        Prediction step length, mm.
    focal_point : float
        Radial position the corrections aim at (the edge), mm.
    feature_shape : tuple of int
        Shape of one tap's features.
    """

    task: ContourTask
    world: ContourWorld
    estimator: Callable[[], StateEstimator]
    where: GridAxis
    what: GridAxis
    weights: tuple[float, float, float]
    iterations: int
    max_corrections: int
    step: float
    focal_point: float
    feature_shape: tuple[int, ...]

    @classmethod
    def of(cls, task: ContourTask) -> ContourTaskView:
        """The view of a contour task."""
        if not isinstance(task, ContourTask):
            raise TypeError(f"expected a ContourTask, got {type(task).__name__}")
        orientation = task.orientation
        return cls(
            task=task,
            world=copy.copy(task.world),
            estimator=task.estimator,
            where=orientation.where_axis,
            what=orientation.what_axis,
            weights=(task.a, task.b, task.g),
            iterations=task.iterations,
            max_corrections=task.max_corrections,
            step=task.step,
            focal_point=task.focal_point,
            feature_shape=_feature_shape(orientation),
        )
