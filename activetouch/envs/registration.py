"""The registered environment ids and the entry points ``gymnasium.make`` calls."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from activetouch.envs.contour import ContourEnv
from activetouch.envs.perception import PerceptionEnv
from activetouch.envs.vector import PerceptionVectorEnv
from activetouch.tasks.contour import ContourTask
from activetouch.tasks.edge import edge_task
from activetouch.tasks.perception import CurvatureTask, OrientationTask

ENV_IDS = (
    "activetouch/Curvature-v0",
    "activetouch/Orientation-v0",
    "activetouch/Contour-v0",
    "activetouch/Edge-v0",
)
"""The ids this package registers with Gymnasium."""

_ENV_OPTIONS = ("observation", "targets", "reach", "estimator")


def _split(options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    env = {k: options.pop(k) for k in _ENV_OPTIONS if k in options}
    return env, options


def curvature_env(render_mode: str | None = None, **options: Any) -> PerceptionEnv:
    """``activetouch/Curvature-v0``: :class:`PerceptionEnv` over a :class:`CurvatureTask`.

    Environment options (``observation``, ``targets``, ``reach``,
    ``estimator``) go to the environment, the rest (``c``, ``seed``,
    ``max_steps``, ...) to the task.
    """
    env, task = _split(options)
    return PerceptionEnv(CurvatureTask(**task), render_mode=render_mode, **env)


def orientation_env(render_mode: str | None = None, **options: Any) -> PerceptionEnv:
    """``activetouch/Orientation-v0``: :class:`PerceptionEnv` over an :class:`OrientationTask`."""
    env, task = _split(options)
    return PerceptionEnv(OrientationTask(**task), render_mode=render_mode, **env)


def contour_env(
    render_mode: str | None = None, offset: float = 0.0, reach: int | None = None, **task: Any
) -> ContourEnv:
    """``activetouch/Contour-v0``: :class:`ContourEnv`; other options go to :class:`ContourTask`."""
    return ContourEnv(ContourTask(**task), offset=offset, reach=reach, render_mode=render_mode)


def edge_env(render_mode: str | None = None, **options: Any) -> PerceptionEnv:
    """``activetouch/Edge-v0``: :class:`PerceptionEnv` over the real TacTip's :class:`EdgeTask`.

    The task is built (its taps read, its models fitted or loaded from the
    cache) here, on ``gymnasium.make``, never on registration. Environment
    options go to the environment, the rest (``folder``, ``rows``, ``c``,
    ``seed``, ``cache``, ``training``, ...) to
    :func:`~activetouch.tasks.edge.edge_task`.
    """
    env, task = _split(options)
    return PerceptionEnv(edge_task(**task), render_mode=render_mode, **env)


def curvature_vector_env(num_envs: int, **options: Any) -> PerceptionVectorEnv:
    """The batched curvature environment, for ``gymnasium.make_vec``.

    ``gymnasium.make_vec("activetouch/Curvature-v0", n,
    vectorization_mode="vector_entry_point")`` builds a
    :class:`~activetouch.envs.vector.PerceptionVectorEnv` of ``n`` episodes.
    """
    env, task = _split(options)
    return PerceptionVectorEnv(CurvatureTask(**task), num_envs, **env)


def orientation_vector_env(num_envs: int, **options: Any) -> PerceptionVectorEnv:
    """The batched orientation environment (:func:`curvature_vector_env` for orientation)."""
    env, task = _split(options)
    return PerceptionVectorEnv(OrientationTask(**task), num_envs, **env)


def register() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (done on import of :mod:`activetouch.envs`)."""
    here = __name__
    entries = (
        (ENV_IDS[0], curvature_env, curvature_vector_env),
        (ENV_IDS[1], orientation_env, orientation_vector_env),
        (ENV_IDS[2], contour_env, None),
        (ENV_IDS[3], edge_env, None),
    )
    for env_id, entry, vector in entries:
        if env_id in gym.registry:
            continue
        gym.register(
            env_id,
            entry_point=f"{here}:{entry.__name__}",
            vector_entry_point=None if vector is None else f"{here}:{vector.__name__}",
            disable_env_checker=False,
        )
