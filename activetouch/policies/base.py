"""The decision maker role (dissertation Figure 3.3) and the threshold decision rule."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from activetouch.actions import Action, Decision, Move
from activetouch.beliefs import AgentState


def check_threshold(threshold: float) -> float:
    """Return a decision threshold as a float, or raise if it is outside (0, 1]."""
    t = float(threshold)
    if not 0.0 < t <= 1.0:
        raise ValueError(f"decision threshold must be in (0, 1], got {threshold}")
    return t


class DecisionMaker(ABC):
    """Turns an agent state into the next action: a :class:`Move` or a :class:`Decision`.

    Subclass this and implement :meth:`decide` (and :meth:`reset` if the
    policy has memory or randomness) to add a policy. A policy that needs the
    raw belief sets ``needs_belief = True`` and reads ``state.belief``.
    """

    needs_belief: bool = False

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: B027
        """Start a new episode; stochastic policies keep ``rng`` for their draws."""

    @abstractmethod
    def decide(self, state: AgentState) -> Action:
        """The action to take in agent state ``state``."""


class ThresholdPolicy(DecisionMaker):
    """Decide once the "what" variable is believed strongly enough; otherwise move.

    The decision rule of section 2.4 (Bayesian sequential analysis): when the
    marginal posterior of the MAP "what" estimate reaches ``threshold``, or
    after ``max_steps`` observations, report the MAP estimates; otherwise
    return :meth:`move` for this state.

    Parameters
    ----------
    threshold : float
        Decision threshold probability, in (0, 1].
    where : str
        Name of the position ("where") variable the policy moves along.
    what : str
        Name of the variable to decide on.
    max_steps : int, optional
        Force a decision after this many observations.
    resolution : float, optional
        Moves are rounded to a multiple of this (task units). Give a
        histogram filter's cell spacing here: its deterministic shift can only
        move the belief by whole cells, and a move it cannot represent lets
        the sensor drift away from its belief, a fraction of a cell per step.
    """

    def __init__(
        self,
        threshold: float,
        where: str = "position",
        what: str = "object",
        max_steps: int | None = None,
        resolution: float | None = None,
    ) -> None:
        self.threshold = check_threshold(threshold)
        if max_steps is not None and int(max_steps) < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.where = where
        self.what = what
        self.max_steps = None if max_steps is None else int(max_steps)
        if resolution is not None and not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a positive number, got {resolution}")
        self.resolution = None if resolution is None else float(resolution)

    def decide(self, state: AgentState) -> Action:
        state.require(self.where, self.what)
        if state.probability[self.what] >= self.threshold:
            return Decision(dict(state.estimate))
        if self.max_steps is not None and state.step >= self.max_steps:
            return Decision(dict(state.estimate), forced=True)
        return self.next_move(state)

    def next_move(self, state: AgentState) -> Move:
        """The move made when not deciding: :meth:`move`, rounded to ``resolution`` if set."""
        delta = self.move(state)
        if self.resolution is not None:
            delta = self.resolution * round(delta / self.resolution)
        return Move({self.where: delta})

    @abstractmethod
    def move(self, state: AgentState) -> float:
        """Displacement along the "where" variable when not deciding (task units)."""
