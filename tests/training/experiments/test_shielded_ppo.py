"""training.experiments.shielded_ppo: a smoke run of PPO fine-tuning under the shield writes a policy folder."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.policies import load_policy  # noqa: E402
from training.experiments import shielded_ppo  # noqa: E402

BASE = "training/zoo/bc-ensemble128-ddp-effort-mix"


def test_smoke_run_writes_a_policy_folder_that_starts_from_the_member(tmp_path):
    out = tmp_path / "run"
    assert shielded_ppo.main([BASE, "--member", "1", "--out", str(out), "--timesteps", "256", "--n-envs", "2",
                              "--n-steps", "64", "--batch-size", "64", "--n-epochs", "1", "--learning-rate", "0",
                              "--eval-freq", "0", "--eval-tasks", "2", "--task-pool", "2"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["algo"] == "bc+shielded-ppo" and meta["base_member"] == 1 and meta["n_timesteps"] >= 256
    assert "training.experiments.shielded_ppo" in meta["command"] and meta["validation_shielded"]["n"] == 2
    policy, base = load_policy(out), load_policy(BASE)
    obs = np.zeros(32, np.float32)
    obs[22] = 0.5
    # learning rate 0: the weights are the member's (policy_1.zip of the ensemble), so the actions are
    np.testing.assert_allclose(policy.predict(obs)[0], base.members_fast[0](base.normalizer.normalize(obs)),
                               atol=1e-6)
