"""The world contract: what a policy acts on and an estimator observes."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from activetouch.actions import Move


class World(ABC):
    """Robot + sensor + object, simulated or real, behind one small contract.

    A world is reset at the start of an episode (drawing its hidden true
    state from the generator it is given), executes moves, and returns one
    observation (a tap) after the reset and after every move, in the manner
    of a Gymnasium environment without rewards: rewards belong to the task.
    """

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> np.ndarray:
        """Draw a new true state, tap once, and return that observation."""

    @abstractmethod
    def act(self, move: Move) -> np.ndarray:
        """Execute a relative move, tap, and return the observation."""

    @property
    @abstractmethod
    def true_state(self) -> dict[str, float]:
        """The hidden state now (task units), for scoring and plotting only."""
