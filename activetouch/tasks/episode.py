"""The perception/control loop: one episode of estimator + policy + world (Figure 3.9)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from activetouch.actions import Decision, Move
from activetouch.beliefs import AgentState
from activetouch.estimators import StateEstimator
from activetouch.policies import DecisionMaker
from activetouch.tasks.reward import bayes_risk_return
from activetouch.tasks.world import World


@dataclass(frozen=True)
class Episode:
    """Record of one episode of the perception/control loop.

    Attributes
    ----------
    true_states : tuple of dict
        The world's true state at every tap (task units), in order.
    actions : tuple of Move
        The moves made between taps (one fewer than the taps).
    states : tuple of AgentState
        The agent state after every tap.
    decision : Decision
        The final inference.
    what : str or None
        The decided variable that :attr:`correct` scores.
    """

    true_states: tuple[dict[str, float], ...]
    actions: tuple[Move, ...]
    states: tuple[AgentState, ...]
    decision: Decision
    what: str | None

    @property
    def taps(self) -> int:
        """Decision time ``T``: the number of taps (observations)."""
        return len(self.states)

    @property
    def true_state(self) -> dict[str, float]:
        """The true state at the first tap."""
        return self.true_states[0]

    @property
    def correct(self) -> bool:
        """Whether the decision of the "what" variable matches the truth."""
        if self.what is None:
            raise ValueError("this episode has no decided variable to score")
        truth = self.true_states[-1][self.what]
        return bool(abs(self.decision.estimate[self.what] - truth) < 1e-9)

    def bayes_risk_return(self, c: float) -> float:
        """Negative Bayes risk ``-(c T + e)`` of section 4.1.2."""
        return float(bayes_risk_return(self.taps, self.correct, c))


def run_episode(
    world: World,
    estimator: StateEstimator,
    policy: DecisionMaker,
    rng: np.random.Generator,
    max_steps: int = 50,
    what: str | None = None,
) -> Episode:
    """Run the loop until the policy decides, or force a decision after ``max_steps`` taps.

    Each step: the world returns a tap, the estimator absorbs it
    (``update``), the policy reads the agent state and either decides or
    moves; a move is executed by the world and predicted by the estimator
    (``predict``) before the next tap (Table 3.1 order), or, for a move with
    ``restart``, the estimator is reset to its prior instead.

    Parameters
    ----------
    world : World
        Simulated or real; reset with ``rng``.
    estimator : StateEstimator
        Reset with ``rng`` at the start.
    policy : DecisionMaker
        Reset with ``rng`` at the start.
    rng : numpy.random.Generator
        The only source of randomness of the episode.
    max_steps : int
        Step limit (taps).
    what : str, optional
        Variable scored by :attr:`Episode.correct`; defaults to ``policy.what``.

    Returns
    -------
    Episode
    """
    if int(max_steps) < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    what = what if what is not None else getattr(policy, "what", None)
    estimator.reset(rng)
    policy.reset(rng)
    observation = world.reset(rng)
    true_states, actions, states = [dict(world.true_state)], [], []
    decision: Decision | None = None
    # the bound methods once, not per tap: the loop's own overhead is a share of a fast step
    update, summary, decide, act = estimator.update, estimator.summary, policy.decide, world.act
    needs_belief = policy.needs_belief
    while decision is None:
        update(observation)
        state = summary()
        states.append(state)
        if needs_belief:
            state = replace(state, belief=estimator.belief)
        action = decide(state)
        if isinstance(action, Decision):
            decision = action
        elif len(states) >= max_steps:
            decision = Decision(dict(state.estimate), forced=True)
        elif isinstance(action, Move):
            actions.append(action)
            observation = act(action)
            if action.restart:
                estimator.reset(rng)
            else:
                estimator.predict(action)
            true_states.append(dict(world.true_state))
        else:
            raise TypeError(f"policy returned {action!r}; expected a Move or a Decision")
    return Episode(tuple(true_states), tuple(actions), tuple(states), decision, what)
