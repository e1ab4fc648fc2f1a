"""Shared helpers of the environment tests."""

import pytest


def _drive(env, policy, seed):
    """One episode of ``env`` with a decision maker's actions; (rewards, last info)."""
    env.reset(seed=seed)
    rewards = []
    while True:
        action = env.action_of(policy.decide(env.agent_state))
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        assert not truncated
        if terminated:
            return rewards, info


@pytest.fixture
def drive():
    """``drive(env, policy, seed)``: run one episode with a decision maker's actions."""
    return _drive
