"""The agent state: the compact summary of a belief that a policy sees."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any


@dataclass(frozen=True)
class AgentState:
    """Augmented state ``<x_MAP, P(x_MAP)>`` of dissertation Table 3.2.

    For every state variable (for example ``"position"`` and ``"object"``)
    the agent state holds the maximum a posteriori estimate of that variable
    and the marginal posterior probability of that estimate, plus the number
    of observations the estimator has absorbed. Decision makers see only this
    summary, never the raw belief, unless they set ``needs_belief = True``, in
    which case the episode runner attaches the belief as ``belief``.

    Parameters
    ----------
    estimate : mapping of str to float
        MAP estimate per state variable, in task units (mm, degrees, or an
        integer class id stored as a float).
    probability : mapping of str to float
        Marginal posterior probability of each estimate, in [0, 1]. For a
        continuous variable estimated by a particle filter this is the weight
        mass near the estimate (see the estimator's documentation).
    step : int
        Number of observations absorbed since the last reset.
    belief : object, optional
        The full belief, attached only on request; excluded from equality.

    Examples
    --------
    >>> s = AgentState({"position": -20.0, "object": 2.0}, {"position": 0.4, "object": 0.9}, 3)
    >>> s.estimate["object"], s.probability["object"], s.step
    (2.0, 0.9, 3)
    """

    estimate: Mapping[str, float]
    probability: Mapping[str, float]
    step: int
    belief: Any = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if set(self.estimate) != set(self.probability):
            raise ValueError(
                "AgentState needs an estimate and a probability for the same variables; "
                f"got estimates for {sorted(self.estimate)} and probabilities for "
                f"{sorted(self.probability)}"
            )
        for name, p in self.probability.items():
            if not 0.0 <= float(p) <= 1.0 + 1e-9:
                raise ValueError(f"probability of {name!r} must be in [0, 1], got {p}")
        if self.step < 0:
            raise ValueError(f"step must be >= 0, got {self.step}")
        object.__setattr__(
            self, "estimate", MappingProxyType({k: float(v) for k, v in self.estimate.items()})
        )
        object.__setattr__(
            self,
            "probability",
            MappingProxyType({k: float(v) for k, v in self.probability.items()}),
        )

    @classmethod
    def of_checked(
        cls, estimate: dict[str, float], probability: dict[str, float], step: int
    ) -> AgentState:
        """The state of float estimates and probabilities an estimator has already checked.

        For an estimator's :meth:`summary` on every tap: the same state as the
        constructor's, without its checks and copies. ``estimate`` and
        ``probability`` must be fresh dicts of Python floats for the same
        variables, the probabilities in [0, 1].

        Examples
        --------
        >>> AgentState.of_checked({"object": 2.0}, {"object": 0.9}, 1) == AgentState(
        ...     {"object": 2}, {"object": 0.9}, 1)
        True
        """
        state = object.__new__(cls)
        object.__setattr__(state, "estimate", MappingProxyType(estimate))
        object.__setattr__(state, "probability", MappingProxyType(probability))
        object.__setattr__(state, "step", step)
        object.__setattr__(state, "belief", None)
        return state

    @property
    def variables(self) -> tuple[str, ...]:
        """Names of the state variables, in the estimator's order."""
        return tuple(self.estimate)

    def require(self, *names: str) -> None:
        """Raise ``ValueError`` unless every name is a variable of this state."""
        estimate = self.estimate
        if all(n in estimate for n in names):
            return
        missing = [n for n in names if n not in estimate]
        if missing:
            raise ValueError(
                f"agent state has no variable(s) {missing}; it has {list(self.estimate)}"
            )
