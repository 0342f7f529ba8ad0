import gymnasium as gym
import numpy as np
import pytest

from pkm_env.envs import register_envs

register_envs()


class SineScript:
    """A cheap deterministic scripted policy (smooth commands), for dataset tests."""

    def __init__(self, amplitude=0.05, period=40):
        self.k = 0
        self.amplitude, self.period = amplitude, period

    def reset(self, task):
        self.k = 0

    def predict(self, obs, deterministic=True):
        self.k += 1
        ph = 2 * np.pi * self.k / self.period
        return (self.amplitude * np.array([np.sin(ph), np.cos(ph) - 1.0, -np.sin(ph)])).astype(np.float32), None


@pytest.fixture
def env():
    e = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="fast")
    yield e
    e.close()


@pytest.fixture(scope="session")
def expert_episodes():
    """The ddp-effort expert on rotate-singular: one clean and two noisy episodes (planned once)."""
    from baselines.planner_policy import PlannerPolicy
    from baselines.rollout import run_episode

    e = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="fast")
    policy = PlannerPolicy("ddp-effort", tracking_time_s=0.1)
    rng = np.random.default_rng(0)
    eps = [run_episode(e, policy, "rotate-singular")]
    eps += [run_episode(e, policy, "rotate-singular", noise_std=0.02, rng=rng) for _ in range(2)]
    e.close()
    return policy, eps
