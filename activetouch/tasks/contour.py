"""Contour following around a disk: the algorithm of dissertation Table 4.1 (section 4.3)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.estimators import StateEstimator
from activetouch.policies import PolicyContext
from activetouch.policies.contour import ContourFamily, ContourFollower
from activetouch.tasks.agents import AgentFactory
from activetouch.tasks.contour_batch import ContourDraws, ContourEngine, ContourPolicy
from activetouch.tasks.datasets import DISK_RADIUS, EDGE_POSITION, TaskData
from activetouch.tasks.episode import Episode, run_episode
from activetouch.tasks.perception import ORIENTATION, OrientationTask
from activetouch.tasks.registry import TaskDefinition
from activetouch.tasks.replay import ReplayTap, ReplayWorld
from activetouch.tasks.task import Task, samples_per_candidate
from activetouch.tasks.world import World


class ContourWorld(World):
    """A sensor moving freely near the edge of a disk, replaying recorded edge taps.

    The simulator of section 4.3.2: for any Cartesian sensor position (work
    frame, mm; the sensor does not rotate) it works out the edge's tangent
    angle in the sensor frame (the polar angle + 90 degrees, disk to the
    left) and the radial position (``edge_position`` on the edge, larger
    outside), and
    replays a recorded tap of the nearest discretised (angle, position).

    Parameters
    ----------
    replay : ReplayWorld
        The recorded edge taps, with "angle" classes and radial "position".
    radius : float
        Disk radius, mm.
    centre : (float, float)
        Disk centre, mm.
    start_offset : float
        Half-width of the uniform radial jitter of the start position, mm.
    edge_position : float
        Radial position label of the edge in the recordings, mm.

    Examples
    --------
    >>> replay = ReplayWorld([0.0, 10.0, 20.0] * 2, [0.0] * 3 + [90.0] * 3, np.eye(6),
    ...                      what_name="angle")
    >>> w = ContourWorld(replay, radius=54.0)
    >>> w.state_of(np.array([[54.0, 0.0], [0.0, 60.0]]))
    (array([ 90., 180.]), array([10., 16.]))
    """

    def __init__(
        self,
        replay: ReplayWorld,
        radius: float = DISK_RADIUS,
        centre: tuple[float, float] = (0.0, 0.0),
        start_offset: float = 1.0,
        edge_position: float = EDGE_POSITION,
    ) -> None:
        if replay.what_name != "angle":
            raise ValueError("a contour world replays taps labelled by edge 'angle'")
        self.replay = replay
        self.radius = float(radius)
        self.centre = np.asarray(centre, dtype=float)
        self.start_offset = float(start_offset)
        self.edge_position = float(edge_position)
        self._rng: np.random.Generator | None = None
        self._xy = np.zeros(2)
        c = replay.classes
        gaps = np.diff(np.r_[c, c[0] + 360.0])
        self._neighbours_suffice = bool(c[0] >= 0.0 and c[-1] < 360.0 and np.all(gaps > 1e-6))

    def state_of(self, xy: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Tangent angle (degrees, [0, 360)) and radial position (mm) of points ``(n, 2)``."""
        d = np.atleast_2d(np.asarray(xy, dtype=float)) - self.centre
        polar = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        angle = np.mod(polar + 90.0, 360.0)
        return angle, np.hypot(d[:, 0], d[:, 1]) - self.radius + self.edge_position

    def start_positions(self, uniforms: ArrayLike) -> np.ndarray:
        """Start positions ``(n, 2)`` mm from two uniform draws in [0, 1) per row ``(n, 2)``.

        A uniform polar angle and a radius jittered uniformly by
        ``start_offset``: ``rng.uniform(0, 2 pi)`` and ``rng.uniform(-s, s)``
        of the same draws (NumPy computes ``low + (high - low) u``).
        """
        u = np.asarray(uniforms, dtype=float).reshape(-1, 2)
        phi = 0.0 + (2 * np.pi - 0.0) * u[:, 0]
        s = self.start_offset
        r = self.radius + (-s + (s - -s) * u[:, 1])
        return self.centre + r[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)

    def reset(self, rng: np.random.Generator) -> ReplayTap:
        self._rng = rng
        self._xy = self.start_positions(rng.random(2))[0]
        return self._tap()

    def act(self, move: Move) -> ReplayTap:
        if self._rng is None:
            raise RuntimeError("reset the world before acting")
        self._xy = self._xy + np.array([move.get("x"), move.get("y")])
        return self._tap()

    def lookup(self, xy: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Recorded tap indices for sensor positions ``(n, 2)`` mm and uniform draws ``(n,)``.

        The recording of the nearest angle class (on the circle) at the
        radial position, drawn among repeats by ``u``
        (:meth:`ReplayWorld.lookup`); vectorised, so a batch engine taps
        exactly as :meth:`act` does.
        """
        angle, r = self.state_of(xy)
        return self.replay.lookup(self.nearest_class(angle), r, u)

    def nearest_class(self, angle: ArrayLike) -> np.ndarray:
        """Index of the angle class nearest to each angle on the circle (degrees, ``(n,)``).

        The first of equally near classes, as ``argmin`` over all classes
        of ``|((class - angle + 180) mod 360) - 180|``; for classes inside
        [0, 360) at least 1e-6 degrees apart only the two neighbours of each
        angle are compared (the same numbers, 18 times less work for 36 classes).
        """
        a = np.asarray(angle, dtype=float).reshape(-1)
        classes = self.replay.classes

        if not self._neighbours_suffice:
            return np.argmin(np.abs((classes - a[:, None] + 180.0) % 360.0 - 180.0), axis=1)
        above = np.searchsorted(classes, a)
        below, above = (above - 1) % classes.size, above % classes.size
        d_below = np.abs((classes[below] - a + 180.0) % 360.0 - 180.0)
        d_above = np.abs((classes[above] - a + 180.0) % 360.0 - 180.0)
        first = np.minimum(below, above)
        return np.where(d_below < d_above, below, np.where(d_above < d_below, above, first))

    def _tap(self) -> ReplayTap:
        i = int(self.lookup(self._xy, [self._rng.random()])[0])
        return ReplayTap(self.replay.features[i], i)

    @property
    def position(self) -> np.ndarray:
        """Sensor position (x, y), mm."""
        return self._xy.copy()

    @property
    def true_state(self) -> dict[str, float]:
        angle, r = self.state_of(self._xy)
        return {
            "x": float(self._xy[0]),
            "y": float(self._xy[1]),
            "angle": float(angle[0]),
            "position": float(r[0]),
        }


@dataclass(frozen=True)
class ContourEpisode:
    """One contour-following episode (eq. 4.1 terms and the trajectory).

    Attributes
    ----------
    taps : int
        ``N_taps``: all taps of the episode.
    active_length : float
        ``L_active``: total length of the active correction moves, mm.
    tracking_error : float
        ``E_track``: sum over iterations of ``|estimated radial position -
        focal point|`` at the end of each correction sequence, mm.
    path : ndarray, shape (taps, 2)
        True sensor position at every tap, mm.
    kind : ndarray of str, shape (taps,)
        ``"start"``, ``"predict"`` (first tap after a prediction step) or
        ``"correct"`` for every tap.
    estimates : ndarray, shape (iterations + 1, 2)
        Estimated (tangent angle deg, radial position mm) at the end of each
        correction sequence.
    true_errors : ndarray, shape (iterations + 1,)
        True radial distance from the edge at the end of each sequence, mm.
    """

    taps: int
    active_length: float
    tracking_error: float
    path: np.ndarray
    kind: np.ndarray
    estimates: np.ndarray
    true_errors: np.ndarray

    @classmethod
    def from_episode(cls, episode: Episode, focal_point: float, where: str = "position"):
        """The eq. 4.1 terms and trajectory of a :class:`ContourFollower` episode.

        A correction sequence ends at the tap before a prediction move
        (``restart``) and at the last tap.
        """
        moves = episode.actions
        ends = [i for i, m in enumerate(moves) if m.restart] + [episode.taps - 1]
        kind = ["start"] + ["predict" if m.restart else "correct" for m in moves]
        track = 0.0
        for i in ends[1:]:
            track += abs(episode.states[i].estimate[where] - focal_point)
        active = 0.0
        for m in moves:
            if not m.restart:
                active += abs(m.get(where))
        return cls(
            episode.taps,
            active,
            track,
            np.array([(s["x"], s["y"]) for s in episode.true_states]),
            np.array(kind),
            np.array(
                [
                    (episode.states[i].estimate["angle"], episode.states[i].estimate[where])
                    for i in ends
                ]
            ),
            np.array([episode.true_states[i][where] - focal_point for i in ends]),
        )

    def contour_return(self, a: float, b: float, g: float) -> float:
        """``-(a N_taps + b L_active + g E_track)`` (eq. 4.1)."""
        return -(a * self.taps + b * self.active_length + g * self.tracking_error)


class ContourTask(Task):
    """Learn ``theta = (threshold, offset deg)`` of the contour-following algorithm (Table 4.1).

    The policy is :class:`~activetouch.policies.contour.ContourFollower`
    (the :class:`~activetouch.policies.contour.ContourFamily`), run by the
    generic loop (:func:`~activetouch.tasks.run_episode`) on a
    :class:`ContourWorld`. Its belief is the orientation task's histogram
    filter over (radial position, angle), restarted for every correction
    sequence (the approximation the dissertation makes). An episode is an
    initial correction sequence plus ``iterations`` iterations; its return
    is eq. 4.1.

    Parameters
    ----------
    a, b, g : float
        Weights of taps, active path length (mm) and tracking error (mm).
    data : TaskData, optional
        Orientation recordings (simulated by default).
    seed : int
        Seed of the simulated data.
    cache : path, optional
        Cache directory of the simulated data.
    iterations : int
        Prediction/correction iterations per episode (50 in the dissertation).
    step : float
        Prediction step length, mm (5 in the dissertation).
    max_corrections : int
        Taps after which a correction sequence is ended regardless.
    threshold_bounds, offset_bounds : (float, float)
        The box of policy parameters.
    focal_point : float
        Radial position the corrections aim at, mm: the edge of the
        recordings (:data:`~activetouch.tasks.datasets.EDGE_POSITION`) by default.
    **options
        Passed to :class:`OrientationTask` (e.g. ``bins``).
    """

    def __init__(
        self,
        a: float = 0.001,
        b: float = 0.001,
        g: float = 0.001,
        data: TaskData | None = None,
        seed: int = 0,
        cache: str | os.PathLike | None = None,
        iterations: int = 50,
        step: float = 5.0,
        max_corrections: int = 20,
        threshold_bounds: tuple[float, float] = (0.05, 0.95),
        offset_bounds: tuple[float, float] = (-45.0, 45.0),
        focal_point: float = EDGE_POSITION,
        **options: Any,
    ) -> None:
        for name, v in (("a", a), ("b", b), ("g", g)):
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"weight {name} must be a non-negative number, got {v}")
        self.a, self.b, self.g = float(a), float(b), float(g)
        if iterations < 1 or max_corrections < 1 or not step > 0:
            raise ValueError("need iterations >= 1, max_corrections >= 1 and step > 0")
        self.iterations, self.step, self.max_corrections = (
            int(iterations),
            float(step),
            int(max_corrections),
        )
        lo, hi = threshold_bounds, offset_bounds
        if not (0 < lo[0] < lo[1] <= 1 and hi[0] < hi[1]):
            raise ValueError("bounds need 0 < threshold low < high <= 1 and offset low < high")
        self.focal_point = float(focal_point)
        self.family = ContourFamily(
            threshold_bounds, offset_bounds, self.focal_point, step, iterations, max_corrections
        )
        self.param_names, self.param_units = self.family.names, self.family.units
        self.param_bounds = self.family.bounds
        self.orientation = OrientationTask(data=data, seed=seed, cache=cache, **options)
        self.world = ContourWorld(self.orientation.world)
        o = self.orientation
        # the vectorised episodes (see the vectorised property)
        self.engine: ContourEngine | None = None
        if o.table is not None:
            self.engine = ContourEngine(self.world, o.table, o.where_axis, o.what_axis)

    def __repr__(self) -> str:
        lo, hi = self.param_bounds
        return (
            f"ContourTask(a={self.a:g}, b={self.b:g}, g={self.g:g}, "
            f"iterations={self.iterations}, step={self.step:g}, "
            f"max_corrections={self.max_corrections}, bounds={lo.tolist()}..{hi.tolist()}, "
            f"data={self.orientation.data_digest()}"
            + ("" if self.focal_point == EDGE_POSITION else f", focal_point={self.focal_point:g}")
            + ")"
        )

    def config(self) -> dict:
        """The task's identity: weights, the policy family and the orientation data."""
        return {
            "task": type(self).__name__,
            "weights": [self.a, self.b, self.g],
            "policy": self.family.config(),
            "orientation": self.orientation.config(),
        }

    def estimator(self) -> StateEstimator:
        """The correction sequences' histogram filter over (radial position, angle)."""
        return self.orientation.estimator()

    def policy(self, theta: ArrayLike) -> ContourFollower:
        """The contour follower of ``theta = (threshold, offset deg)``."""
        if np.shape(theta) != (2,):
            raise ValueError(f"theta must be (threshold, offset deg), got {theta!r}")
        t = self.check_thetas(theta)[0]
        o = self.orientation
        return self.family.policy(t, PolicyContext(o.where_name, o.what_name))

    def episode(self, theta: ArrayLike, rng: np.random.Generator) -> ContourEpisode:
        """Follow the contour for one episode with ``theta = (threshold, offset deg)``."""
        policy = self.policy(theta)
        run = run_episode(self.world, self.estimator(), policy, rng, policy.max_taps)
        return ContourEpisode.from_episode(run, self.focal_point, self.orientation.where_name)

    def episode_return(self, episode: ContourEpisode) -> float:
        """``-(a N_taps + b L_active + g E_track)`` (eq. 4.1)."""
        return episode.contour_return(self.a, self.b, self.g)

    @property
    def vectorised(self) -> bool:
        """Whether episodes run on the vectorised engine.

        True when the policy family declares the contour follower as its fast
        path, the orientation task's estimator factory declares the histogram
        filter's, the world replays the orientation task's test taps, and
        :meth:`policy` and :meth:`estimator` are this class's (a subclass
        that overrides them runs the generic loop, so its own are used).
        """
        return (
            self.engine is not None
            and self.engine.world is self.world
            and self.family.fast_path is ContourFollower
            and isinstance(self.orientation.agent, AgentFactory)
            and self.orientation.agent.fast_path
            and type(self).policy is ContourTask.policy
            and type(self).estimator is ContourTask.estimator
        )

    @property
    def engine_policy(self) -> ContourPolicy:
        """The followers' fixed settings, as the engine takes them."""
        f = self.family
        return ContourPolicy(f.focal_point, f.step, f.iterations, f.max_corrections)

    def run_batch(
        self,
        thetas: ArrayLike,
        rng: np.random.Generator | None = None,
        draws: ContourDraws | None = None,
    ) -> np.ndarray:
        """Vectorised returns of one episode per row of ``thetas`` (n, 2).

        The episodes' randomness comes from ``rng`` or is given as ``draws``
        (see :class:`~activetouch.tasks.contour_batch.ContourEngine`). Only for
        a task whose :attr:`vectorised` is true.
        """
        if not self.vectorised or self.engine is None:
            raise ValueError(f"{self!r} has no vectorised engine: use returns() or batch()")
        thresholds, offsets = self.family.engine_parameters(self.check_thetas(thetas))
        batch = self.engine.run(thresholds, offsets, self.engine_policy, rng, draws)
        return batch.returns(self.a, self.b, self.g)

    def returns(self, thetas: ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """Return of one episode per row of ``thetas`` (n, 2), vectorised when possible.

        On the engine the episodes draw from ``rng`` in another order than
        the loop, so the numbers are the loop's in distribution only; use
        :meth:`batch` (one generator per episode) for the loop's numbers.
        """
        if self.vectorised:
            return self.run_batch(thetas, rng)
        return super().returns(thetas, rng)

    def batch(self, thetas: ArrayLike, rngs: list[list[np.random.Generator]]) -> np.ndarray:
        """Returns of ``samples`` episodes per candidate; ``rngs[i][s]`` drives each episode.

        On the fast path every episode draws from its own generator what the
        generic loop would, so the numbers are the loop's, bit for bit.
        """
        if not self.vectorised:
            return super().batch(thetas, rngs)
        t = self.check_thetas(thetas)
        samples = samples_per_candidate(rngs, len(t))
        gens = [g for row in rngs for g in row]
        draws = ContourDraws.per_episode(gens, self.engine_policy.max_taps)
        out = self.run_batch(np.repeat(t, samples, axis=0), draws=draws)
        return out.reshape(len(t), samples)

    def surface(
        self, thresholds: ArrayLike, offsets: ArrayLike, samples: int, rng: np.random.Generator
    ) -> np.ndarray:
        """Mean return over a grid of (threshold, offset), shape (T, O).

        All episodes draw from ``rng``: on the fast path in one engine call
        (the numbers are then the loop's in distribution, see :meth:`returns`).
        """
        thr, off = np.asarray(thresholds, float), np.asarray(offsets, float)
        if samples < 1:
            raise ValueError("samples must be >= 1")
        if self.vectorised:
            grid = np.stack(np.meshgrid(thr, off, indexing="ij"), axis=-1).reshape(-1, 2)
            flat = self.run_batch(np.repeat(grid, samples, axis=0), rng)
            return flat.reshape(thr.size, off.size, samples).mean(axis=2)
        out = np.empty((thr.size, off.size))
        for i, t in enumerate(thr):
            for j, o in enumerate(off):
                out[i, j] = np.mean([self.objective([t, o], rng) for _ in range(samples)])
        return out


CONTOUR = TaskDefinition(
    "contour",
    ContourTask,
    "follow a disk's edge by prediction and correction (section 4.3)",
    cost="weights",
    threshold_high=0.95,
    data=ORIENTATION.name,
    labels=ORIENTATION.labels,
)
DEFINITIONS = (CONTOUR,)
"""The task definitions of this module, which the registry loads."""
