"""The discrete action set of the environments: decide, or move along the "where" axis."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from activetouch.actions import Action, Decision, Move

DECIDE = 0
"""The action that ends the episode (perception) or the correction sequence (contour)."""


class MoveSet:
    """Action ``0`` decides; every other action is a move along "where" in whole cells.

    Relative moves (the default): action ``k >= 1`` moves ``k - 1 - reach``
    cells, so the actions ``1 .. 2 reach + 1`` span ``-reach .. +reach``
    cells. With ``targets``, action ``k >= 1`` instead moves the sensor from
    its estimated "where" position to ``targets[k - 1]`` (rounded to whole
    cells, as :class:`~activetouch.policies.ActiveFocal` with a resolution
    does): the active focal policy of any target is then one action.

    Parameters
    ----------
    spacing : float
        Cell width of the "where" axis, mm.
    reach : int
        Largest relative move, cells (>= 1).
    targets : array_like of float, optional
        Target positions, mm.

    Examples
    --------
    >>> moves = MoveSet(0.5, reach=4)
    >>> moves.n, moves.delta(6, estimate=3.0)
    (10, 0.5)
    >>> MoveSet(0.5, 4, targets=[10.0]).delta(1, estimate=8.2)
    2.0
    """

    def __init__(self, spacing: float, reach: int, targets: ArrayLike | None = None) -> None:
        if not (np.isfinite(spacing) and spacing > 0):
            raise ValueError(f"spacing must be a positive number of mm, got {spacing}")
        if int(reach) < 1:
            raise ValueError(f"reach must be >= 1 cell, got {reach}")
        self.spacing, self.reach = float(spacing), int(reach)
        if targets is None:
            self.targets = None
        else:
            t = np.asarray(targets, dtype=float).reshape(-1)
            if t.size == 0 or not np.all(np.isfinite(t)):
                raise ValueError(f"targets must be a non-empty list of finite mm, got {targets!r}")
            self.targets = t
        self.n = 1 + (2 * self.reach + 1 if self.targets is None else self.targets.size)
        """Number of actions."""

    def cells(self, actions: ArrayLike, estimates: ArrayLike) -> np.ndarray:
        """Cells moved by each (non-decide) action from each estimated position (vectorised)."""
        a = np.asarray(actions, dtype=np.intp)
        if self.targets is None:
            return a - 1 - self.reach
        target = self.targets[np.clip(a - 1, 0, self.targets.size - 1)]
        return np.rint((target - np.asarray(estimates, dtype=float)) / self.spacing).astype(np.intp)

    def delta(self, action: int, estimate: float) -> float:
        """The move of one action from the estimated position ``estimate``, mm."""
        if not 1 <= int(action) < self.n:
            raise ValueError(f"action {action} is not a move (1..{self.n - 1})")
        if self.targets is None:
            return self.spacing * (int(action) - 1 - self.reach)
        target = float(self.targets[int(action) - 1])
        return self.spacing * round((target - estimate) / self.spacing)

    def action_of(self, action: Action, where: str) -> int:
        """The action index of a decision maker's :class:`Move` or :class:`Decision`.

        A move must be a whole number of cells within reach. Only relative
        move sets map moves: a target's move depends on the estimate.
        """
        if isinstance(action, Decision):
            return DECIDE
        if not isinstance(action, Move):
            raise TypeError(f"expected a Move or a Decision, got {action!r}")
        if self.targets is not None:
            raise ValueError("a move set of targets cannot map a relative move to an action")
        cells = round(action.get(where) / self.spacing)
        if abs(cells * self.spacing - action.get(where)) > 1e-9 * self.spacing:
            raise ValueError(f"move {action.get(where)} mm is not a whole number of cells")
        if abs(cells) > self.reach:
            raise ValueError(f"move of {cells} cells is beyond reach ({self.reach})")
        return cells + 1 + self.reach
