"""Tasks by name (through the task registry), and a picklable stand-in that workers build."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activetouch.tasks.registry import task_definition, task_names
from activetouch.tasks.task import Task

TASKS = task_names()
"""The built-in and installed task names (see :mod:`activetouch.tasks.registry`)."""


def make_task(
    name: str,
    c: float = 0.1,
    weights: tuple[float, float, float] = (0.001, 0.001, 0.001),
    seed: int = 0,
    cache: str | os.PathLike | None = None,
    **options: Any,
) -> Task:
    """Build a registered task by name.

    Parameters
    ----------
    name : str
        A registered task (:func:`~activetouch.tasks.registry.task_names`):
        the dissertation's ``curvature``, ``orientation`` and ``contour``
        (sections 4.1-4.3) or one of a user's.
    c : float
        Decision-time cost, for tasks whose reward is weighted by one.
    weights : (a, b, g)
        Weights of eq. 4.1, for tasks weighted that way (contour).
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
    return task_definition(name).make(c=c, weights=weights, seed=seed, cache=cache, **options)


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
        A registered task name (see :func:`~activetouch.tasks.registry.task_names`).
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

    def curves(self, thetas: np.ndarray, rngs: list[np.random.Generator]) -> tuple[Any, np.ndarray]:
        """The task's recorded episodes (``curves`` of the perception tasks)."""
        return self.task.curves(thetas, rngs)

    def __repr__(self) -> str:
        return repr(self.task)
