import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("minari")

from baselines.policies import load_policy  # noqa: E402
from training import BEST_NETWORK  # noqa: E402
from training.cli import main  # noqa: E402

ENV = "pkm_env/Redundant3PRRR-v0"


def _config(tmp_path, algo):
    common = {"n_envs": 2, "policy": "MlpPolicy", "env_kwargs": "dict(task='random')", "eval_episodes": 1,
              "eval_freq": 200, "checkpoint_freq": 200}
    extra = {"ppo": {"n_timesteps": 256, "n_steps": 64, "batch_size": 64, "n_epochs": 2,
                     "policy_kwargs": "dict(net_arch=[16, 16])"},
             "sac": {"n_timesteps": 300, "learning_starts": 100, "batch_size": 32, "buffer_size": 1000,
                     "policy_kwargs": "dict(net_arch=[16, 16])"},
             "bc": {"n_timesteps": 128, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "bc_epochs": 3,
                    "bc_batch_size": 64, "policy_kwargs": "dict(net_arch=[16, 16])"}}[algo]
    import yaml

    if algo == "ppo":           # rl-zoo3's own format: env_kwargs a mapping, the periodic evaluation a callback
        periodic = {k: common.pop(k) for k in ("eval_episodes", "eval_freq", "checkpoint_freq")}
        common |= {"env_kwargs": {"task": "random"}, "callback": [{"training.rl_zoo.ValidationCallback": periodic}]}
    path = tmp_path / f"{algo}.yaml"
    path.write_text(yaml.safe_dump({ENV: common | extra}))
    return str(path)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_pkm_train_rl_smoke(tmp_path, algo, capsys):
    out = tmp_path / algo
    args = ["train", "--algo", algo, "--config", _config(tmp_path, algo), "--seed", "3", "--out", str(out),
            "--no-progress"]
    assert main(args) == 0
    for f in ("policy.zip", "obs_norm.npz", "meta.json", "validation.json"):
        assert (out / f).is_file(), f
    assert any((out / "tb").rglob("events.out.tfevents*"))
    assert any((out / "checkpoints").iterdir())
    assert (out / "best" / "policy.zip").is_file()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["algo"] == algo and meta["seed"] == 3 and meta["n_timesteps"] >= 256
    assert meta["training_time_s"] > 0
    best_meta = json.loads((out / "best" / "meta.json").read_text())      # the time to reach the kept checkpoint
    assert 0 < best_meta["training_time_s"] <= meta["training_time_s"]
    policy = load_policy(out)
    a, _ = policy.predict(np.zeros(32, np.float32))
    assert a.shape == (3,) and np.all(np.abs(a) <= 1)
    # pkm evaluate --planner PATH reproduces the evaluation entry of that task
    from training.evaluate import evaluate_policy

    entry = evaluate_policy(policy, [("rotate-singular", None)])["tasks"][0]
    capsys.readouterr()
    assert main(["evaluate", "--planner", str(out), "--task", "rotate-singular", "--json", "--no-disturbance"]) == 0
    printed = json.loads(capsys.readouterr().out)
    for k in ("peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity", "stroke_ok", "speed_ok",
              "singularity_crossing"):
        assert printed[k] == pytest.approx(entry[k], rel=1e-9, nan_ok=True), k
    # never overwrite without --force
    (out / "marker").write_text("x")
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err and (out / "marker").exists()


def test_pkm_train_bc_smoke_and_bad_dataset(tmp_path, capsys):
    data = tmp_path / "demos"
    assert main(["demos", "--expert", "ddp-effort", "--task", "rotate-singular", "--episodes", "1",
                 "--out", str(data), "--no-progress"]) == 0
    out = tmp_path / "bc"
    cfg = _config(tmp_path, "bc")
    assert main(["train", "--algo", "bc", "--config", cfg, "--dataset", str(data), "--out", str(out),
                 "--no-progress"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["algo"] == "bc+ppo" and meta["dataset"]["episodes"] == 1
    curve = json.loads((out / "bc_curve.json").read_text())
    assert len(curve["train_loss"]) == 3
    load_policy(out)
    assert main(["train", "--algo", "bc", "--config", cfg, "--dataset", str(tmp_path / "nothing"),
                 "--out", str(tmp_path / "bc2"), "--no-progress"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "bc2").exists()


def test_pkm_train_dagger_in_acceleration_mode(tmp_path, capsys):
    """bc + DAgger (acceleration mode, DART noise) through pkm train on two datasets (their tasks kept for
    DAgger's labels); a velocity config refuses the dataset."""
    import yaml

    data, data2 = tmp_path / "demos", tmp_path / "demos2"
    for folder, task in ((data, "rotate-singular"), (data2, "line-singular")):
        assert main(["demos", "--expert", "ddp-effort", "--task", task, "--episodes", "1",
                     "--action-mode", "acceleration", "--out", str(folder), "--no-progress"]) == 0
    hp = {"n_envs": 1, "policy": "MlpPolicy", "policy_kwargs": "dict(net_arch=[16, 16])", "eval_episodes": 1,
          "env_kwargs": "dict(task='random', action_mode='acceleration')", "n_timesteps": 0, "bc_epochs": 2,
          "bc_batch_size": 64, "dagger_iterations": 1, "dagger_epochs": 1, "dagger_noise_std": 0.1}
    cfg = tmp_path / "dagger.yaml"
    cfg.write_text(yaml.safe_dump({ENV: hp}))
    out = tmp_path / "dagger"
    assert main(["train", "--algo", "bc", "--config", str(cfg), "--dataset", f"{data},{data2}", "--out", str(out),
                 "--no-progress"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["algo"] == "bc+dagger" and meta["env_kwargs"]["action_mode"] == "acceleration"
    assert meta["dataset"]["episodes"] == 2
    dagger_curve = json.loads((out / "dagger_curve.json").read_text())
    assert len(dagger_curve["added"]) == 1 and dagger_curve["added"][0] > 0      # visited states were labelled
    assert meta["dagger"]["action_mode"] == "acceleration" and meta["dagger"]["noise_std"] == 0.1
    assert meta["dataset"]["experts"] == ["ddp-effort"]
    history = json.loads((out / "validation.json").read_text())
    assert [h["step"] for h in history] == [0, 1]           # the clone, then the DAgger round
    assert (out / "best" / "meta.json").is_file()
    policy = load_policy(out)
    assert policy.meta["env_kwargs"]["action_mode"] == "acceleration"
    # labels of one action mode never train a policy of the other
    cfg_v = tmp_path / "velocity.yaml"
    cfg_v.write_text(yaml.safe_dump({ENV: hp | {"env_kwargs": "dict(task='random')", "dagger_iterations": 0}}))
    assert main(["train", "--algo", "bc", "--config", str(cfg_v), "--dataset", str(data), "--out",
                 str(tmp_path / "v"), "--no-progress"]) == 2
    assert "action_mode='acceleration'" in capsys.readouterr().err and not (tmp_path / "v").exists()
    # nor do labels of another force margin (another admissible interval)
    cfg_m = tmp_path / "margin.yaml"
    cfg_m.write_text(yaml.safe_dump({ENV: hp | {"env_kwargs": "dict(task='random', action_mode='acceleration', "
                                                               "force_margin=0.1)", "dagger_iterations": 0}}))
    assert main(["train", "--algo", "bc", "--config", str(cfg_m), "--dataset", str(data), "--out",
                 str(tmp_path / "m"), "--no-progress"]) == 2
    assert "force_margin=0.02" in capsys.readouterr().err and not (tmp_path / "m").exists()


def _finetune_config(tmp_path, **env):
    import yaml

    meta = json.loads(open("training/zoo/ppo-accel-minrig/meta.json").read())
    env_kwargs = dict(meta["env_kwargs"]) | env
    cfg = {"init_policy": "training/zoo/ppo-accel-minrig", "n_envs": 2, "n_timesteps": 128, "policy": "MlpPolicy",
           "env_kwargs": env_kwargs, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 1e-4,
           "eval_episodes": 1, "eval_freq": 0, "checkpoint_freq": 0,
           "policy_kwargs": "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"}
    path = tmp_path / "ft.yaml"
    path.write_text(yaml.safe_dump({ENV: cfg}))
    return str(path)


def test_ppo_fine_tuning_starts_from_the_saved_policy(tmp_path):
    """init_policy: round 0 of the validation is the saved policy itself; its spaces must agree."""
    out = tmp_path / "ft"
    args = ["train", "--algo", "ppo", "--config", _finetune_config(tmp_path, rigidity_threshold=0.7), "--seed", "1",
            "--out", str(out), "--no-progress"]
    assert main(args) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["init_policy"] == "training/zoo/ppo-accel-minrig" and meta["env_kwargs"]["rigidity_threshold"] == 0.7
    from training.evaluate import evaluate_policy

    saved = load_policy("training/zoo/ppo-accel-minrig")
    round0 = json.loads((out / "validation.json").read_text())[0]        # before any update: the saved policy
    ref = evaluate_policy(saved, [("random", 9000)], env_kwargs={"action_mode": "acceleration",
                                                                 "observation": "lookahead"})["summary"]["random"]
    assert round0["step"] == 0
    for k in ("success_rate", "mean_min_rigidity", "mean_peak_effort_ratio"):
        assert round0[k] == pytest.approx(ref[k], rel=1e-12), k
    tuned = load_policy(out)
    np.testing.assert_array_equal(tuned.normalizer.mean, saved.normalizer.mean)   # statistics kept
    w0 = np.concatenate([p.detach().numpy().ravel() for p in saved.model.policy.parameters()])
    w1 = np.concatenate([p.detach().numpy().ravel() for p in tuned.model.policy.parameters()])
    assert w0.shape == w1.shape and not np.array_equal(w0, w1)          # and PPO updated the weights
    bad = _finetune_config(tmp_path, action_mode="velocity")
    with pytest.raises(Exception, match="action_mode"):
        from training.train import train

        train("ppo", bad, out=tmp_path / "bad", progress=False)


def test_bc_continues_a_saved_policy_with_its_statistics(tmp_path):
    """bc + init_policy: cloning starts from the saved network and keeps its observation statistics."""
    import yaml

    data = tmp_path / "demos"
    assert main(["demos", "--expert", "ddp-effort", "--task", "rotate-singular", "--episodes", "1",
                 "--action-mode", "acceleration", "--observation", "lookahead", "--out", str(data),
                 "--no-progress"]) == 0
    meta = json.loads(open("training/zoo/ppo-accel-minrig/meta.json").read())
    hp = {"init_policy": "training/zoo/ppo-accel-minrig", "policy": "MlpPolicy", "env_kwargs": meta["env_kwargs"],
          "policy_kwargs": "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)",
          "n_timesteps": 0, "bc_epochs": 1, "bc_batch_size": 64, "bc_learning_rate": 1e-5, "eval_episodes": 1}
    cfg = tmp_path / "bc_init.yaml"
    cfg.write_text(yaml.safe_dump({ENV: hp}))
    out = tmp_path / "bc_init"
    assert main(["train", "--algo", "bc", "--config", str(cfg), "--dataset", str(data), "--out", str(out),
                 "--no-progress"]) == 0
    saved, tuned = load_policy("training/zoo/ppo-accel-minrig"), load_policy(out)
    assert json.loads((out / "meta.json").read_text())["init_policy"] == "training/zoo/ppo-accel-minrig"
    np.testing.assert_array_equal(tuned.normalizer.mean, saved.normalizer.mean)
    np.testing.assert_array_equal(tuned.normalizer.var, saved.normalizer.var)
    w0 = np.concatenate([p.detach().numpy().ravel() for p in saved.model.policy.parameters()])
    w1 = np.concatenate([p.detach().numpy().ravel() for p in tuned.model.policy.parameters()])
    step = np.abs(w1 - w0).max()
    assert 0 < step < 1e-2                                # a few small Adam steps from the saved weights


def test_ppo_fine_tuning_widens_the_network_to_an_extending_observation_set(tmp_path):
    """A "lookahead" policy fine-tuned in "horizon": the new inputs start at weight 0, so round 0 of the
    validation is the saved policy's own result; the new entries' statistics come from the driven envs."""
    out = tmp_path / "wide"
    args = ["train", "--algo", "ppo", "--config", _finetune_config(tmp_path, observation="horizon"), "--seed", "2",
            "--out", str(out), "--no-progress"]
    assert main(args) == 0
    from training.evaluate import evaluate_policy

    saved = load_policy("training/zoo/ppo-accel-minrig")
    round0 = json.loads((out / "validation.json").read_text())[0]
    ref = evaluate_policy(saved, [("random", 9000)], env_kwargs={"action_mode": "acceleration",
                                                                 "observation": "lookahead"})["summary"]["random"]
    for k in ("success_rate", "mean_min_rigidity", "mean_peak_effort_ratio"):   # (float32 sums of 49, not 43)
        assert round0[k] == pytest.approx(ref[k], rel=1e-6), k
    tuned = load_policy(out)
    assert tuned.meta["env_kwargs"]["observation"] == "horizon" and tuned.normalizer.dim == 49
    np.testing.assert_array_equal(tuned.normalizer.mean[:43], saved.normalizer.mean)   # the saved statistics
    new_std = np.sqrt(tuned.normalizer.var[43:])
    assert np.all(np.isfinite(tuned.normalizer.mean[43:])) and np.all(new_std >= 1e-3)
    assert 0.0 < tuned.normalizer.mean[44] < 3.0          # time to the worst pose [s]: measured, not the 0 default
    w = tuned.model.policy.mlp_extractor.policy_net[0].weight.detach().numpy()
    assert w.shape == (256, 49) and np.any(w[:, 43:] != 0)                  # trained from the 0 start
    with pytest.raises(Exception, match="observation"):                     # narrowing is not widening
        from training.train import train

        train("ppo", _finetune_config(tmp_path, observation="basic"), out=tmp_path / "narrow", progress=False)


def test_pkm_train_distil_from_a_shipped_teacher(tmp_path):
    """algo distil: round 0 of the validation is the init policy; the rounds' labels are the teacher's; the
    saved student round-trips; a teacher of other action settings and a held-out start seed are refused."""
    import yaml

    meta = json.loads(open(f"training/zoo/{BEST_NETWORK}/meta.json").read())
    hp = {"distil_teacher": "training/zoo/ensemble-accel-optimal-horizon",
          "init_policy": f"training/zoo/{BEST_NETWORK}", "policy": "MlpPolicy",
          "policy_kwargs": "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)",
          "env_kwargs": meta["env_kwargs"], "distil_tasks": 2, "distil_first_seed": 8999, "distil_iterations": 2,
          "distil_epochs": 1, "distil_noise_std": 0.03, "bc_batch_size": 256, "eval_episodes": 1, "n_timesteps": 0}
    cfg = tmp_path / "distil.yaml"
    cfg.write_text(yaml.safe_dump({ENV: hp}))
    out = tmp_path / "distil"
    assert main(["train", "--algo", "distil", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 0
    saved = json.loads((out / "meta.json").read_text())
    assert saved["algo"] == "distil" and saved["teacher"] == hp["distil_teacher"]
    curve = json.loads((out / "distil_curve.json").read_text())
    assert curve["tasks"] == {"first_seed": 8999, "last_seed": 9100, "n": 2}     # the validation seeds skipped
    assert curve["beta"] == [1.0, 0.5] and all(a > 0 for a in curve["added"])
    history = json.loads((out / "validation.json").read_text())
    assert [h["step"] for h in history] == [0, 1, 2]
    init = load_policy(f"training/zoo/{BEST_NETWORK}")
    from training.evaluate import evaluate_policy

    ref = evaluate_policy(init, [("random", 9000)])["summary"]["random"]
    # the student is the init network's float32 copy; a shipped int16 network runs its own compiled pass on the
    # same weights (baselines.int16_weights), equal to float32 round-off: the episodes agree to ~1e-8
    tol = 1e-6 if init.meta.get("weight_format", "float32") != "float32" else 1e-12
    assert history[0]["mean_min_rigidity"] == pytest.approx(ref["mean_min_rigidity"], rel=tol)
    student = load_policy(out)
    np.testing.assert_array_equal(student.normalizer.var, init.normalizer.var)   # the ignored inputs stay ignored
    obs = np.zeros((4, 49), np.float32)
    assert student.predict(obs)[0].shape == (4, 3) and not student.members
    from training.train import train

    for bad, match in (({"env_kwargs": meta["env_kwargs"] | {"action_mode": "velocity"}}, "action_mode"),
                       ({"distil_first_seed": 10000}, "distil_first_seed"),
                       ({"distil_first_seed": 19999}, "test seeds 20000-20999"),
                       ({"distil_first_seed": 30899}, "validation seeds 30000-30899"),
                       ({"distil_failure_effort": "yes"}, "distil_failure_effort"),
                       ({"distil_rigidity_fraction": 1.2, "distil_failure_replans": 2}, "distil_rigidity_fraction"),
                       ({"distil_rigidity_fraction": 0.8}, "needs distil_failure_replans"),
                       ({"distil_rigidity_weight": 0}, "distil_rigidity_weight")):
        cfg.write_text(yaml.safe_dump({ENV: hp | bad}))
        with pytest.raises(Exception, match=match):
            train("distil", str(cfg), out=tmp_path / "bad", progress=False)
        assert not (tmp_path / "bad").exists()                  # refused before anything was written


def test_pkm_train_distil_from_scratch_then_ppo(tmp_path):
    """No init_policy: the student starts fresh with the teacher's observation statistics; with n_timesteps > 0
    PPO follows and the curve counts its env steps (step 0: the distilled network)."""
    import yaml

    meta = json.loads(open(f"training/zoo/{BEST_NETWORK}/meta.json").read())
    hp = {"distil_teacher": f"training/zoo/{BEST_NETWORK}", "policy": "MlpPolicy",
          "policy_kwargs": "dict(net_arch=[16, 16])", "env_kwargs": meta["env_kwargs"], "distil_tasks": 1,
          "distil_iterations": 1, "distil_epochs": 1, "bc_batch_size": 256, "eval_episodes": 1, "n_timesteps": 64,
          "n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "eval_freq": 0, "checkpoint_freq": 0}
    cfg = tmp_path / "distil.yaml"
    cfg.write_text(yaml.safe_dump({ENV: hp}))
    out = tmp_path / "distil-ppo"
    assert main(["train", "--algo", "distil", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 0
    saved = json.loads((out / "meta.json").read_text())
    assert saved["algo"] == "distil+ppo" and "init_policy" not in saved
    assert [h["step"] for h in json.loads((out / "validation.json").read_text())] == [0, 64]
    teacher = load_policy(hp["distil_teacher"])
    student = load_policy(out)
    np.testing.assert_array_equal(student.normalizer.mean, teacher.normalizer.mean)
    np.testing.assert_array_equal(student.normalizer.var, teacher.normalizer.var)
