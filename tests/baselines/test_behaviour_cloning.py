import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402

from baselines.behaviour_cloning import behaviour_cloning, discounted_returns  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.policies import SavedPolicy  # noqa: E402
from baselines.rollout import run_episode  # noqa: E402

torch.set_num_threads(1)


class RandomPolicy:
    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, 3).astype(np.float32), None


def _data(episodes):
    obs = np.concatenate([e.observations[:-1] for e in episodes])
    lab = np.concatenate([e.labels for e in episodes])
    return obs, lab


def test_discounted_returns_by_hand():
    r = discounted_returns([1.0, 2.0, 3.0, 4.0], [True, False, True, False], 0.5)
    np.testing.assert_allclose(r, [1 + 0.5 * 2, 2, 3 + 0.5 * 4, 4])


def test_bc_loss_falls_and_the_clone_beats_a_random_policy(env, expert_episodes):
    _, episodes = expert_episodes
    obs, lab = _data(episodes)
    model = PPO("MlpPolicy", env, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64])))
    norm = ObsNormalizer.identity(32)     # the env's observations are O(1); standardising them hurts
    res = behaviour_cloning(model, obs, lab, normalizer=norm, epochs=60, batch_size=64, learning_rate=2e-3,
                            seed=0)
    assert res.train_loss[-1] < 0.2 * res.train_loss[0]
    assert res.validation_loss[-1] < 0.2 * res.validation_loss[0]
    clone = SavedPolicy(model, norm, {"name": "clone"}, ".")
    cloned = run_episode(env, clone, "rotate-singular")
    randoms = [run_episode(env, RandomPolicy(s), "rotate-singular") for s in range(3)]
    assert cloned.rewards.sum() > max(r.rewards.sum() for r in randoms)
    peak = max(i["peak_effort_ratio"] for i in cloned.infos[1:])
    assert peak < min(max(i["peak_effort_ratio"] for i in r.infos[1:]) for r in randoms)
    # the clone follows the expert: it runs to the end with actions close to the expert's clean labels
    assert len(cloned) == len(episodes[0])
    assert np.abs(cloned.actions - episodes[0].labels).mean() < 0.1


def test_bc_on_a_sac_actor(env, expert_episodes):
    _, episodes = expert_episodes
    obs, lab = _data(episodes)
    model = SAC("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[64, 64]))
    res = behaviour_cloning(model, obs, lab, normalizer=ObsNormalizer.fit(obs), epochs=20, batch_size=64, seed=0)
    assert res.train_loss[-1] < 0.3 * res.train_loss[0]


def test_bc_rejects_mismatched_data(env):
    model = PPO("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]))
    with pytest.raises(ValueError, match="observation size"):
        behaviour_cloning(model, np.zeros((10, 31)), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="share N"):
        behaviour_cloning(model, np.zeros((10, 32)), np.zeros((9, 3)))
