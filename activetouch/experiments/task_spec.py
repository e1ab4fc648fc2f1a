"""The three tasks by name, and a picklable stand-in that workers turn into the real task."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activetouch.tasks.contour import ContourTask
from activetouch.tasks.edge import EdgeTask, edge_task
from activetouch.tasks.perception import CurvatureTask, OrientationTask

TASKS = ("curvature", "orientation", "contour", "edge")
"""Task names accepted by :func:`make_task` and the command line."""


def make_task(
    name: str,
    c: float = 0.1,
    weights: tuple[float, float, float] = (0.001, 0.001, 0.001),
    seed: int = 0,
    cache: str | os.PathLike | None = None,
    **options: Any,
) -> CurvatureTask | OrientationTask | ContourTask | EdgeTask:
    """Build a task by name.

    Parameters
    ----------
    name : {"curvature", "orientation", "contour", "edge"}
        Section 4.1, 4.2 or 4.3 of the dissertation, or the edge task on
        real TacTip taps (:func:`~activetouch.tasks.edge.edge_task`: ``seed``
        is its split seed, ``folder=`` its data).
    c : float
        Decision-time cost of the perception tasks (ignored by contour).
    weights : (a, b, g)
        Weights of eq. 4.1 for the contour task (ignored by the others).
    seed : int
        Seed of the simulated data.
    cache : path, optional
        Dataset cache directory.
    **options
        Task options (``threshold_bounds``, ``max_steps``, ``estimator``, ...).

    Examples
    --------
    >>> make_task("pouring")
    Traceback (most recent call last):
    ...
    ValueError: unknown task 'pouring'; choose from curvature, orientation, contour, edge
    """
    if name == "curvature":
        return CurvatureTask(c=c, seed=seed, cache=cache, **options)
    if name == "orientation":
        return OrientationTask(c=c, seed=seed, cache=cache, **options)
    if name == "contour":
        a, b, g = weights
        return ContourTask(a=a, b=b, g=g, seed=seed, cache=cache, **options)
    if name == "edge":
        return edge_task(c=c, seed=seed, cache=cache, **options)
    raise ValueError(f"unknown task {name!r}; choose from {', '.join(TASKS)}")


_BUILT: dict[tuple, Any] = {}


@dataclass(frozen=True)
class TaskSpec:
    """A task described by its arguments: small to pickle, built once per process.

    The search layer ships the objective to worker processes (or a Dask
    cluster) with every trial. A task holds megabytes of likelihood tables,
    so workers receive this spec instead and build (or load from the
    dataset cache) the task the first time they need it.

    Parameters
    ----------
    name : str
        Task name (see :data:`TASKS`).
    arguments : dict
        Keyword arguments of :func:`make_task`.

    Examples
    --------
    >>> spec = TaskSpec("curvature", {"c": 0.1})
    >>> spec.task is spec.task
    True
    """

    name: str
    arguments: dict[str, Any] = field(default_factory=dict)

    @property
    def _key(self) -> tuple:
        return (self.name, repr(sorted(self.arguments.items())))

    @property
    def task(self) -> Any:
        """The task (built on first use in this process)."""
        key = self._key
        if key not in _BUILT:
            _BUILT[key] = make_task(self.name, **self.arguments)
        return _BUILT[key]

    def __call__(self, theta: np.ndarray, rng: np.random.Generator) -> float:
        return self.task.objective(theta, rng)

    def batch(self, thetas: np.ndarray, rngs: list[list[np.random.Generator]]) -> np.ndarray:
        """The task's vectorised path (``batch`` of the perception tasks)."""
        return self.task.batch(thetas, rngs)

    def __repr__(self) -> str:
        return repr(self.task)
