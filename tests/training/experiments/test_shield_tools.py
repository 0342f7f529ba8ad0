"""Smoke tests of the self-distillation and ensemble scripts.

(``training.experiments.shield_demos``, ``training.experiments.assemble_ensemble``)
"""

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402

from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.policies import load_policy, prepare_output_dir, save_policy  # noqa: E402


def _single(tmp_path, name, seed):
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular")
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", policy_kwargs=dict(net_arch=[16, 16], log_std_init=-3))
    out = prepare_output_dir(tmp_path / name)
    save_policy(model, ObsNormalizer(np.zeros(32), np.ones(32)), out,
                meta={"algo": "bc", "env_kwargs": {"task": "random"}, "seed": seed, "command": f"test {seed}",
                      "training_time_s": 1.5})
    env.close()
    return out


def test_assemble_ensemble_acts_with_the_members_mean(tmp_path):
    from training.experiments.assemble_ensemble import main

    a, b = _single(tmp_path, "a", 1), _single(tmp_path, "b", 2)
    assert main([str(a), str(b), "--out", str(tmp_path / "ens")]) == 0
    ens, pa, pb = load_policy(tmp_path / "ens"), load_policy(a), load_policy(b)
    assert ens.meta["ensemble_size"] == 2 and ens.meta["training_time_s"] == 3.0
    obs = np.random.default_rng(0).uniform(-1, 1, (8, 32)).astype(np.float32)
    want = 0.5 * (pa.predict(obs)[0] + pb.predict(obs)[0])
    np.testing.assert_allclose(ens.predict(obs)[0], want, atol=1e-6)
    with pytest.raises(Exception, match="exists"):
        main([str(a), str(b), "--out", str(tmp_path / "ens")])      # never overwritten without --force
    meta_b = json.loads((b / "meta.json").read_text())
    meta_b.pop("training_time_s")
    (b / "meta.json").write_text(json.dumps(meta_b))
    assert main([str(a), str(b), "--out", str(tmp_path / "ens2")]) == 0
    assert load_policy(tmp_path / "ens2").meta["training_time_s"] is None       # unknown, not 1.5 s


def test_an_ensemble_ships_with_each_members_learning_curve(tmp_path, monkeypatch):
    from training import ship
    from training.experiments.assemble_ensemble import main

    a, b, c = _single(tmp_path, "a", 1), _single(tmp_path, "b", 2), _single(tmp_path, "c", 3)
    history = [{"step": s, "success_rate": r, "mean_min_rigidity": k} for s, r, k in [(0, 0.5, 0.4), (1, 0.9, 0.6)]]
    (a / "validation.json").write_text(json.dumps(history))
    (c / "validation.json").write_text(json.dumps(history[:1]))      # b has none
    assert main([str(a), str(b), str(c), "--out", str(tmp_path / "ens")]) == 0
    ens = tmp_path / "ens"
    assert sorted(p.name for p in ens.glob("validation_member*.json")) == ["validation_member0.json",
                                                                          "validation_member2.json"]
    assert json.loads((ens / "validation_member0.json").read_text()) == history
    assert load_policy(ens).meta["member_algos"] == ["bc", "bc", "bc"]
    monkeypatch.setattr(ship, "_write_eval", lambda out, name, meta: None)    # not the 102 held-out tasks here
    assert ship.main([str(ens), "--name", "ens-shipped", "--zoo", str(tmp_path / "zoo")]) == 0
    out = tmp_path / "zoo" / "ens-shipped"
    for i in (0, 2):
        assert (out / f"validation_member{i}.json").read_text() == (ens / f"validation_member{i}.json").read_text()
        assert (out / f"learning_curve_member{i}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "learning_curve_member1.png").exists() and not (out / "learning_curve.png").exists()


def test_shield_demos_records_the_executed_commands(tmp_path):
    pytest.importorskip("minari")
    from baselines.demonstrations import load_transitions
    from baselines.shield import save_shielded_policy
    from training.experiments.shield_demos import main

    base = _single(tmp_path, "base", 3)
    shielded = prepare_output_dir(tmp_path / "shielded")
    save_shielded_policy(base, shielded)
    assert main([str(shielded), "--episodes", "2", "--seed", "1000", "--out", str(tmp_path / "data")]) == 0
    tr = load_transitions(tmp_path / "data")
    assert tr.episode_starts.sum() == 2 and tr.observations.shape[1] == 32
    np.testing.assert_array_equal(tr.labels, tr.actions)                 # no noise: labels = executed commands
    # the executed commands are the shield's: replaying the shielded policy gives the same first actions
    policy = load_policy(shielded)
    from baselines.rollout import run_episode
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="random", episode_scores="fast")
    ep = run_episode(env, policy, "random", tr.tasks[0][1])
    np.testing.assert_array_equal(ep.actions, tr.actions[: len(ep)])
    env.close()
