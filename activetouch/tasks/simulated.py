"""A world in which the simulated TacTip taps at the true, continuous state (no replay grid)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Move
from activetouch.data import TapDataset
from activetouch.hardware.sim import SimulatedTacTip
from activetouch.tasks.datasets import CYLINDER_DIAMETERS, curvature_scene, orientation_scene
from activetouch.tasks.protocols import curvature_protocol, orientation_protocol
from activetouch.tasks.world import World

Site = Callable[[float, float], np.ndarray]
"""``site(what, where) -> pose``: the work-frame tap pose (6,) of a state."""


class SimulatedFocalWorld(World):
    """The simulated TacTip tapping wherever the sensor really is.

    A :class:`~activetouch.tasks.replay.ReplayWorld` can only return a
    recorded tap, so its true states lie on the recording grid (0.1 mm for
    the curvature data, 0.5 mm and 10 degrees for the orientation data) and
    a sensor between recorded positions feels the nearest one. Here every
    tap is simulated at the true state itself: a continuous position, and a
    "what" variable that is either one of a few classes (the cylinder) or a
    continuous angle drawn uniformly over its period. This is the world in
    which a grid filter's resolution limits its accuracy and a continuous
    filter's does not (dissertation appendix B.4).

    Each tap is the mean pin displacement over the tap's frames
    (:meth:`TapDataset.mean_displacement <activetouch.data.TapDataset.mean_displacement>`,
    254 values, pixels), the features the tasks' estimators use. The
    sensor's noise is drawn from the generator the world is reset with.

    Parameters
    ----------
    sensor : SimulatedTacTip
        The sensor and the scene it touches.
    site : callable
        ``site(what, where) -> pose (6,)``, mm and degrees.
    where_name, what_name : str
        Names of the two variables in moves and true states.
    where_range : (float, float)
        Range of the position, mm: a reset draws it uniformly, moves are clipped to it.
    what_values : array_like, optional
        The classes of the "what" variable, drawn uniformly at a reset.
    what_period : float, optional
        Instead of classes: a periodic "what" variable (an angle, degrees)
        drawn uniformly over ``[0, what_period)``.
    depth : float
        Press depth of every tap, mm.
    start : (float, float), optional
        ``(what, where)`` to start every episode from, instead of a random draw.

    Examples
    --------
    >>> world = SimulatedFocalWorld.curvature()
    >>> tap = world.reset(np.random.default_rng(0))
    >>> tap.shape, sorted(world.true_state)
    ((254,), ['object', 'position'])
    >>> _ = world.act(Move({"position": 100.0}))
    >>> world.true_state["position"]
    0.0
    """

    def __init__(
        self,
        sensor: SimulatedTacTip,
        site: Site,
        where_name: str,
        what_name: str,
        where_range: tuple[float, float],
        what_values: ArrayLike | None = None,
        what_period: float | None = None,
        depth: float = 5.0,
        start: tuple[float, float] | None = None,
    ) -> None:
        if (what_values is None) == (what_period is None):
            raise ValueError("give exactly one of what_values (classes) and what_period (angles)")
        lo, hi = (float(v) for v in where_range)
        if not lo < hi:
            raise ValueError(f"where_range needs low < high, got {where_range}")
        if what_values is not None:
            what_values = np.asarray(what_values, dtype=float)
            if what_values.ndim != 1 or what_values.size == 0:
                raise ValueError("what_values must be a non-empty 1-D array of classes")
        elif not what_period > 0:
            raise ValueError(f"what_period must be > 0, got {what_period}")
        self.sensor = sensor
        self.site = site
        self.where_name, self.what_name = where_name, what_name
        self.where_range = (lo, hi)
        self.what_values = what_values
        self.what_period = None if what_period is None else float(what_period)
        self.depth = float(depth)
        self.start = start
        self._rng: np.random.Generator | None = None
        self._what = 0.0
        self._x = 0.0

    @classmethod
    def curvature(cls, start: tuple[float, float] | None = None) -> SimulatedFocalWorld:
        """The five cylinders of section 4.1 (object ids 0-4), positions -40 to 0 mm."""
        scene, axes = curvature_scene()

        def site(what: float, where: float) -> np.ndarray:
            # the curvature protocol's frame: the cylinder's axis is at -20 mm
            return curvature_protocol([axes[int(what)]], offsets=[where + 20.0]).sites[0].pose

        sensor = SimulatedTacTip(scene, rng=0)  # rng replaced at every reset
        ids = np.arange(len(CYLINDER_DIAMETERS), dtype=float)
        return cls(sensor, site, "position", "object", (-40.0, 0.0), what_values=ids, start=start)

    @classmethod
    def orientation(cls, start: tuple[float, float] | None = None) -> SimulatedFocalWorld:
        """The 54 mm disk edge of section 4.2: any tangent angle, positions 0 to 19.5 mm."""
        disk, edge = orientation_scene()

        def site(what: float, where: float) -> np.ndarray:
            return orientation_protocol(edge, angles=[what], positions=[where]).sites[0].pose

        sensor = SimulatedTacTip(disk, rng=0)
        return cls(sensor, site, "position", "angle", (0.0, 19.5), what_period=360.0, start=start)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self._rng = rng
        self.sensor.rng = rng  # the episode's generator drives the sensor noise too
        if self.start is not None:
            self._what, self._x = (float(v) for v in self.start)
        else:
            if self.what_values is not None:
                self._what = float(self.what_values[rng.integers(self.what_values.size)])
            else:
                self._what = float(rng.uniform(0.0, self.what_period))
            self._x = float(rng.uniform(*self.where_range))
        return self._tap()

    def act(self, move: Move) -> np.ndarray:
        if self._rng is None:
            raise RuntimeError("reset the world before acting")
        self._x = float(np.clip(self._x + move.get(self.where_name), *self.where_range))
        return self._tap()

    def _tap(self) -> np.ndarray:
        pose = self.site(self._what, self._x)
        tap = self.sensor.taps_at(pose[None, :], self.depth)
        return TapDataset(tap).mean_displacement()[0]

    @property
    def true_state(self) -> dict[str, float]:
        return {self.where_name: self._x, self.what_name: self._what}
