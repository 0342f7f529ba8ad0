import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO, SAC  # noqa: E402

from baselines.errors import CheckpointError, OutputExistsError  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.policies import load_policy, prepare_output_dir, save_policy  # noqa: E402


@pytest.fixture(params=[PPO, SAC])
def saved(request, tmp_path, env):
    model = request.param("MlpPolicy", env, seed=1, device="cpu", policy_kwargs=dict(net_arch=[32, 32]))
    rng = np.random.default_rng(0)
    norm = ObsNormalizer(rng.normal(size=32), rng.uniform(0.5, 2.0, size=32))
    out = prepare_output_dir(tmp_path / "pol")
    save_policy(model, norm, out, meta={"algo": "test", "env_kwargs": {}})
    return model, norm, out


def test_save_load_gives_identical_actions(saved, env):
    model, norm, out = saved
    policy = load_policy(out, env=env)
    obs = np.stack([env.observation_space.sample() for _ in range(20)])
    expected, _ = model.predict(norm.normalize(obs), deterministic=True)
    assert policy.fast is not None                      # the numpy forward pass is used for MLP policies
    got, _ = policy.predict(obs)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)   # float32 torch vs float64 numpy
    one, _ = policy.predict(obs[3])
    np.testing.assert_allclose(one, expected[3], rtol=1e-5, atol=1e-6)
    # the loaded SB3 model itself is identical to the saved one
    policy.fast = None
    exact, _ = policy.predict(obs)
    np.testing.assert_array_equal(exact, expected)
    assert load_policy(out / "policy.zip").meta["algo"] == "test"


def test_missing_corrupt_and_mismatched_checkpoints(saved, tmp_path, env):
    _, _, out = saved
    with pytest.raises(CheckpointError, match="does not exist"):
        load_policy(tmp_path / "nope")
    (out / "obs_norm.npz").rename(out / "x.npz")
    with pytest.raises(CheckpointError, match="lacks obs_norm.npz"):
        load_policy(out)
    (out / "obs_norm.npz").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_policy(out)
    (out / "x.npz").rename(out / "obs_norm.npz")
    zip_bytes = (out / "policy.zip").read_bytes()
    (out / "policy.zip").write_bytes(zip_bytes[: len(zip_bytes) // 3])
    with pytest.raises(CheckpointError, match="could not be loaded"):
        load_policy(out)
    (out / "policy.zip").write_bytes(zip_bytes)
    meta = json.loads((out / "meta.json").read_text())
    (out / "meta.json").write_text("{")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps(meta | {"format": "other"}))
    with pytest.raises(CheckpointError, match="format"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps(meta | {"observation_shape": [31]}))
    with pytest.raises(CheckpointError, match="inconsistent"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps(meta))
    other = gym.make("CartPole-v1")
    with pytest.raises(CheckpointError, match="observation space"):
        load_policy(out, env=other)
    policy = load_policy(out, env=env)
    with pytest.raises(CheckpointError, match="expects observations"):
        policy.predict(np.zeros(31))


def test_output_folder_is_never_overwritten_without_force(tmp_path):
    out = tmp_path / "o"
    prepare_output_dir(out)
    (out / "keep.txt").write_text("x")
    with pytest.raises(OutputExistsError, match="--force"):
        prepare_output_dir(out)
    assert (out / "keep.txt").is_file()
    prepare_output_dir(out, force=True)
    assert not (out / "keep.txt").exists()
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputExistsError, match="is a file"):
        prepare_output_dir(tmp_path / "f", force=True)


def test_normalizer_matches_vecnormalize_arithmetic(env):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("pkm_env/Redundant3PRRR-v0", episode_scores=None)]),
                        norm_reward=False)
    rng = np.random.default_rng(2)
    norm = ObsNormalizer(rng.normal(size=32), rng.uniform(0.1, 3.0, size=32), clip=5.0)
    norm.to_vecnormalize(venv)
    obs = rng.normal(size=(7, 32)).astype(np.float32) * 4
    np.testing.assert_allclose(venv.normalize_obs(obs), norm.normalize(obs), rtol=1e-6, atol=1e-6)
    back = ObsNormalizer.from_vecnormalize(venv)
    np.testing.assert_array_equal(back.mean, norm.mean)


def test_ensemble_folder_acts_with_the_mean_action(tmp_path, env):
    models = [PPO("MlpPolicy", env, seed=s, device="cpu", policy_kwargs=dict(net_arch=[16])) for s in range(3)]
    norm = ObsNormalizer.identity(32)
    out = prepare_output_dir(tmp_path / "ens")
    save_policy(models[0], norm, out, meta={"algo": "bc-ensemble3"}, members=models[1:])
    policy = load_policy(out, env=env)
    assert json.loads((out / "meta.json").read_text())["ensemble_size"] == 3 and len(policy.members) == 2
    obs = np.stack([env.observation_space.sample() for _ in range(5)])
    mean = np.mean([m.predict(obs, deterministic=True)[0] for m in models], axis=0)
    assert policy.stacked is not None                  # the batched numpy ensemble
    np.testing.assert_allclose(policy.predict(obs)[0], mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(policy.predict(obs[2])[0], mean[2], rtol=1e-5, atol=1e-6)
    policy.stacked = None                              # the per-member numpy path
    np.testing.assert_allclose(policy.predict(obs)[0], mean, rtol=1e-5, atol=1e-6)
    (out / "policy_2.zip").unlink()
    with pytest.raises(CheckpointError, match="policy_2.zip"):
        load_policy(out)
