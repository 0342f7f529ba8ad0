"""The shipped PPO/SAC configs under rl-zoo3 itself: a smoke run, and a 2-trial -optimize into a journal file."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rl_zoo3")
optuna = pytest.importorskip("optuna")

ROOT = Path(__file__).resolve().parents[2]
ENV = "pkm_env/Redundant3PRRR-v0"
SMALL = {"ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
         "sac": ["n_envs:2", "learning_starts:64", "batch_size:32", "buffer_size:1000"]}


def _zoo(args, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    res = subprocess.run([sys.executable, "-m", "rl_zoo3.train", "--env", ENV, "--gym-packages", "pkm_env",
                          "--eval-freq", "-1", "--num-threads", "1", "-f", str(cwd / "logs"), *args],
                         cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_shipped_config_runs_unchanged_under_rl_zoo3(tmp_path, algo):
    conf = ROOT / "training" / "configs" / f"{algo}.yaml"
    _zoo(["--algo", algo, "-conf", str(conf), "-n", "256", "--hyperparams", *SMALL[algo]], tmp_path)
    (run,) = (tmp_path / "logs" / algo).iterdir()
    assert (run / f"{ENV.replace('/', '-')}.zip").is_file() or any(run.rglob("*.zip"))
    assert any(run.rglob("vecnormalize.pkl"))             # the config's normalize entry was applied
    config = next(run.rglob("config.yml")).read_text()
    assert "task: random" in config and "ValidationCallback" in config


#: the sampler's seed (``--seed``): the same trials every run, and cheap ones (seed 2's random sampler draws
#: n_steps 32 with 1 and 10 epochs; an unseeded run drew up to n_steps 4096, batch 4, 20 epochs: minutes)
SWEEP_SEED = "2"


def test_optimize_two_trials_into_a_journal_file(tmp_path):
    journal = tmp_path / "sweep.log"
    conf = ROOT / "training" / "configs" / "ppo.yaml"
    _zoo(["--algo", "ppo", "-conf", str(conf), "-optimize", "--seed", SWEEP_SEED, "--n-trials", "2", "--n-jobs", "1",
          "-n", "256",
          "--sampler", "random", "--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "1",
          "--storage", str(journal), "--study-name", "pkm-test", "--no-optim-plots", "--hyperparams", "n_envs:2"],
         tmp_path)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(journal)))
    study = optuna.load_study(study_name="pkm-test", storage=storage)
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(done) == 2 and all("learning_rate" in t.params for t in done)
    assert [t.user_attrs["n_steps"] for t in done] == [32, 32]          # the seeded sampler's draws


def test_optimize_can_rank_the_trials_by_the_validation_success(tmp_path):
    """`python -m training.rl_zoo optimize`: the trial's value is the validation score, not the mean reward."""
    import json

    from training.rl_zoo import validation_score

    journal = tmp_path / "sweep.log"
    conf = ROOT / "training" / "configs" / "ppo.yaml"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    res = subprocess.run([sys.executable, "-m", "training.rl_zoo", "optimize", "--env", ENV, "--gym-packages",
                          "pkm_env", "--num-threads", "1", "-f", str(tmp_path / "logs"), "--algo", "ppo", "-conf",
                          str(conf), "-optimize", "--seed", SWEEP_SEED, "--n-trials", "1", "--n-jobs", "1", "-n", "256",
                          "--sampler",
                          "random", "--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "2", "--storage",
                          str(journal), "--study-name", "pkm-val", "--no-optim-plots", "--hyperparams", "n_envs:2"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(journal)))
    (trial,) = [t for t in optuna.load_study(study_name="pkm-val", storage=storage).trials
                if t.state == optuna.trial.TrialState.COMPLETE]
    history = json.loads((tmp_path / "validation-trial" / "validation.json").read_text())
    assert history[-1]["n"] == 2 and trial.value == validation_score(history[-1])
