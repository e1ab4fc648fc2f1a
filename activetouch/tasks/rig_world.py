"""The online world: episodes on a rig, each tap made by the arm and read through the sensor."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.hardware.collect import approach_pose
from activetouch.hardware.robot import Robot
from activetouch.hardware.sensor import TactileSensor
from activetouch.tasks.world import World


class TapSites(Protocol):
    """Where a task's taps are: a bench of :mod:`activetouch.tasks.benches`."""

    task: str
    where: str
    what: str
    depth: float
    clearance: float

    def pose(self, what: float, where: float) -> np.ndarray: ...


class RigWorld(World):
    """A world whose taps are real: the arm moves, the sensor taps, the features come back.

    The hidden state is a class of the "what" variable (an object id or an
    edge angle) and a "where" position, mm. A reset draws them from the
    episode's generator as :class:`~activetouch.tasks.replay.ReplayWorld`
    does (the class uniformly, the position uniformly from ``positions``),
    sends the arm to that site's approach pose by ``travel`` (up and over the
    bench), and taps. A move shifts the position, clipped to the range of
    ``positions`` (the sensor never leaves the range it was trained on),
    moves straight to the new approach pose at the clearance height, and
    taps. A tap goes down from the approach pose, presses ``depth`` mm and
    comes back up, every move through the robot's limit-checked
    :meth:`~activetouch.hardware.robot.Robot.move_linear`.

    Parameters
    ----------
    robot : Robot
        The arm.
    sensor : TactileSensor
        The sensor it carries.
    sites : TapSites
        The task's bench: ``sites.pose(what, where)`` is the tap pose.
    classes : array_like
        The "what" values an episode may draw.
    positions : array_like
        The "where" positions an episode may start at, mm.
    features : callable
        ``features(tap) -> observation`` for a tap of shape (frames, pins, 2).
    travel : callable, optional
        ``travel(pose)`` takes the arm to an episode's first approach pose by
        a safe route; a straight move by default.

    Examples
    --------
    >>> from activetouch.hardware import WorkspaceLimits
    >>> from activetouch.tasks.benches import CurvatureBench
    >>> from activetouch.hardware.sim import SimulatedRobot, SimulatedTacTip
    >>> bench = CurvatureBench([[0, 0, 0, 0, 0, 0], [150, 0, 0, 0, 0, 0]], diameters=[30, 40])
    >>> robot = SimulatedRobot(WorkspaceLimits([-50, -50, -10], [200, 50, 50], 50, 50))
    >>> world = RigWorld(robot, SimulatedTacTip(bench.scene(), rng=0), bench, [0, 1],
    ...                  np.arange(-24.0, -15.0), lambda tap: tap.mean(axis=0).ravel())
    >>> world.reset(np.random.default_rng(1)).shape, world.true_state
    ((254,), {'position': -20.0, 'object': 0.0})
    >>> _ = world.act(Move({"position": 50.0}))  # clipped to the trained range
    >>> world.true_state["position"], robot.pose[:3].tolist()
    (-16.0, [4.0, 0.0, 5.0])
    """

    def __init__(
        self,
        robot: Robot,
        sensor: TactileSensor,
        sites: TapSites,
        classes: ArrayLike,
        positions: ArrayLike,
        features: Callable[[np.ndarray], np.ndarray],
        travel: Callable[[np.ndarray], None] | None = None,
    ) -> None:
        self.robot, self.sensor, self.sites = robot, sensor, sites
        self.classes = np.unique(np.asarray(classes, dtype=float))
        self.positions = np.unique(np.asarray(positions, dtype=float))
        if self.classes.size == 0 or self.positions.size == 0:
            raise ValueError("a rig world needs at least one class and one position")
        self.features = features
        self.travel = travel if travel is not None else robot.move_linear
        self.where_name, self.what_name = sites.where, sites.what
        self._x: float | None = None
        self._k = 0

    def __repr__(self) -> str:
        # stable across processes: it is part of the task's repr in the trial log header
        return (
            f"RigWorld({self.sites.task}, {self.what_name}={self.classes.tolist()}, "
            f"{self.where_name}={self.positions[0]:g}..{self.positions[-1]:g} mm, "
            f"depth={self.sites.depth:g} mm)"
        )

    def clip(self, x: float) -> float:
        """A position clipped to the range of :attr:`positions`, mm."""
        return float(np.clip(x, self.positions[0], self.positions[-1]))

    def approach(self, what: float, where: float) -> np.ndarray:
        """The approach pose above the tap site of ``(what, where)``."""
        return approach_pose(self.sites.pose(what, where), self.sites.clearance)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self._k = int(rng.integers(self.classes.size))
        self._x = float(self.positions[rng.integers(self.positions.size)])
        self.travel(self.approach(self.classes[self._k], self._x))
        return self._tap()

    def act(self, move: Move) -> np.ndarray:
        if self._x is None:
            raise RuntimeError("reset the world before acting")
        self._x = self.clip(self._x + move.get(self.where_name))
        self.robot.move_linear(self.approach(self.classes[self._k], self._x))
        return self._tap()

    def _tap(self) -> np.ndarray:
        what = self.classes[self._k]
        pose = self.sites.pose(what, self._x)
        tap = self.sensor.tap(self.robot, pose, self.sites.depth)
        self.robot.move_linear(self.approach(what, self._x))
        return self.features(tap)

    @property
    def true_state(self) -> dict[str, float]:
        if self._x is None:
            raise RuntimeError("reset the world first")
        return {self.where_name: self._x, self.what_name: float(self.classes[self._k])}
