"""The action mode of a saved policy: written into ``meta.json``, checked against the env when loading."""

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402

from baselines.errors import CheckpointError  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.policies import load_policy, prepare_output_dir, save_policy  # noqa: E402

ENV_ID = "pkm_env/Redundant3PRRR-v0"


@pytest.mark.parametrize("mode", ["velocity", "acceleration"])
def test_policy_records_its_action_mode_and_refuses_the_other(tmp_path, mode):
    env = gym.make(ENV_ID, action_mode=mode)
    other = gym.make(ENV_ID, action_mode={"velocity": "acceleration", "acceleration": "velocity"}[mode])
    model = PPO("MlpPolicy", env, seed=1, device="cpu", policy_kwargs=dict(net_arch=[8]))
    norm = ObsNormalizer(np.zeros(32), np.ones(32))
    out = save_policy(model, norm, prepare_output_dir(tmp_path / "pol"),
                      meta={"algo": "test", "env_kwargs": {"action_mode": mode}})
    assert json.loads((out / "meta.json").read_text())["action_mode"] == mode
    policy = load_policy(out, env=env)
    assert policy.predict(env.reset(seed=0)[0])[0].shape == (3,)
    with pytest.raises(CheckpointError, match=f"action_mode='{mode}'.*action_mode='{other.unwrapped.action_mode}'"):
        load_policy(out, env=other)


def test_folder_without_action_mode_is_a_velocity_policy(tmp_path):
    env = gym.make(ENV_ID)
    model = PPO("MlpPolicy", env, seed=1, device="cpu", policy_kwargs=dict(net_arch=[8]))
    out = save_policy(model, ObsNormalizer(np.zeros(32), np.ones(32)), prepare_output_dir(tmp_path / "pol"),
                      meta={"algo": "test", "env_kwargs": {}})
    meta = json.loads((out / "meta.json").read_text())
    assert meta.pop("action_mode") == "velocity"
    (out / "meta.json").write_text(json.dumps(meta))            # as the folders saved before the mode existed
    load_policy(out, env=env)
    with pytest.raises(CheckpointError, match="action_mode='velocity'"):
        load_policy(out, env=gym.make(ENV_ID, action_mode="acceleration"))
