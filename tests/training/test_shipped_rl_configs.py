"""The shipped acceleration-mode RL configs train (a few thousand steps) and their policies round-trip."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("rl_zoo3")

from baselines.errors import CheckpointError  # noqa: E402
from baselines.policies import load_policy  # noqa: E402
from training.cli import main  # noqa: E402
from training.evaluate import evaluate_policy, make_eval_env, policy_env_kwargs  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name,algo,steps", [("ppo_accel", "ppo", 2048), ("tqc_accel", "tqc", 600)])
def test_acceleration_config_trains_and_round_trips(tmp_path, name, algo, steps, capsys):
    if algo == "tqc":
        pytest.importorskip("sb3_contrib")
    import yaml

    conf = yaml.safe_load((ROOT / "training" / "configs" / f"{name}.yaml").read_text())
    section = next(iter(conf.values()))
    assert section["env_kwargs"]["action_mode"] == "acceleration"
    # the shipped file, made small: fewer envs and a shorter rollout / warm-up, one validation task
    section.update({"n_envs": 4})
    if algo == "ppo":
        section.update({"n_steps": 256, "batch_size": 256})
    else:
        section.update({"learning_starts": 200, "batch_size": 64})
    section["callback"] = [{"training.rl_zoo.ValidationCallback": {"eval_freq": 0, "eval_episodes": 1}}]
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(conf))
    out = tmp_path / name
    assert main(["train", "--algo", algo, "--config", str(path), "--seed", "1", "--out", str(out),
                 "--timesteps", str(steps), "--no-progress"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["env_kwargs"]["action_mode"] == "acceleration" and meta["n_timesteps"] >= steps
    policy = load_policy(out)
    kwargs = policy_env_kwargs(policy)
    assert kwargs["action_mode"] == "acceleration"
    # the evaluation runs the policy in the mode it was trained in, and a CLI run reproduces its entry
    entry = evaluate_policy(policy, [("rotate-singular", None)])["tasks"][0]
    capsys.readouterr()
    assert main(["evaluate", "--planner", str(out), "--task", "rotate-singular", "--json", "--no-disturbance"]) == 0
    printed = json.loads(capsys.readouterr().out)
    for k in ("peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity"):
        assert printed[k] == pytest.approx(entry[k], rel=1e-9, nan_ok=True), k
    # loading it into an env of the other mode is a clear error
    with pytest.raises(CheckpointError, match="action_mode"):
        load_policy(out, env=make_eval_env({"action_mode": "velocity"}))
    a, _ = policy.predict(np.zeros(policy.observation_space.shape, np.float32))     # 43: the lookahead set
    assert a.shape == (3,) and np.all(np.abs(a) <= 1)
