"""Running an environment with a decision maker's actions (shared by the environment tests).

A plain module with a unique name: a second ``conftest.py`` beside another
directory's would clash with it in pytest's default import mode.
"""


def drive(env, policy, seed):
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
