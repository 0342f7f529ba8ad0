import json

import numpy as np
import pytest

pytest.importorskip("minari")

from baselines.demonstrations import (  # noqa: E402
    dataset_metadata,
    find_dataset,
    info_arrays,
    load_dataset,
    load_transitions,
    recording_kwargs,
    recover_environment,
    write_dataset,
)
from baselines.errors import DatasetError  # noqa: E402
from baselines.recording import training_seeds  # noqa: E402
from baselines.rollout import run_episode  # noqa: E402

from .conftest import SineScript  # noqa: E402


@pytest.fixture
def episodes(env):
    rng = np.random.default_rng(3)
    return [run_episode(env, SineScript(), "rotate-singular"),
            run_episode(env, SineScript(0.03, 25), "line-singular", noise_std=0.01, rng=rng)]


def test_round_trip_gives_the_same_arrays(tmp_path, env, episodes):
    path = write_dataset(tmp_path / "ds", episodes, dataset_name="script-test", env=env, algorithm_name="script")
    assert (path / "data" / "main_data.hdf5").is_file()
    ds = load_dataset(tmp_path / "ds", env=env)
    assert ds.total_episodes == 2 and ds.total_steps == sum(len(e) for e in episodes)
    for ep, back in zip(episodes, ds.iterate_episodes()):
        np.testing.assert_array_equal(back.observations, ep.observations)
        np.testing.assert_array_equal(back.actions, ep.actions)
        np.testing.assert_array_equal(back.rewards, ep.rewards)
        np.testing.assert_array_equal(back.terminations, ep.terminations)
        np.testing.assert_array_equal(back.truncations, ep.truncations)
        infos = info_arrays(ep)
        assert set(infos) == set(back.infos)
        for k, v in infos.items():
            np.testing.assert_array_equal(np.asarray(back.infos[k]), v)
        # the per-step info is the env's own, row i+1 = info of step i
        np.testing.assert_array_equal(back.infos["peak_effort_ratio"][1:],
                                      [i["peak_effort_ratio"] for i in ep.infos[1:]])
        np.testing.assert_array_equal(back.infos["expert_action"][:-1], ep.labels)
    # flat transitions: labels differ from executed actions only where noise was added
    tr = load_transitions(tmp_path / "ds")
    n0 = len(episodes[0])
    np.testing.assert_array_equal(tr.labels[:n0], tr.actions[:n0])
    assert np.abs(tr.labels[n0:] - tr.actions[n0:]).max() > 1e-3
    assert tr.episode_starts.sum() == 2 and tr.episode_starts[0] and tr.episode_starts[n0]
    assert tr.scores[0]["peak_effort_ratio"] == pytest.approx(episodes[0].final_info["episode_scores"]
                                                              ["peak_effort_ratio"])


def test_relative_output_folder(tmp_path, env, episodes, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write_dataset("rel/ds", episodes[:1], dataset_name="r", env=env, algorithm_name="s")
    assert path == (tmp_path / "rel" / "ds" / "pkm" / "r-v0")
    np.testing.assert_array_equal(load_transitions("rel/ds").actions, episodes[0].actions)


def test_missing_corrupt_and_mismatched_datasets(tmp_path, env, episodes):
    with pytest.raises(DatasetError, match="does not exist"):
        load_dataset(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="no Minari dataset"):
        load_dataset(tmp_path / "empty")
    path = write_dataset(tmp_path / "ds", episodes[:1], dataset_name="a", env=env, algorithm_name="s")
    (path / "data" / "main_data.hdf5").write_bytes(b"not an hdf5 file")
    with pytest.raises(DatasetError, match="corrupt"):
        load_transitions(tmp_path / "ds")
    path = write_dataset(tmp_path / "ds2", episodes[:1], dataset_name="b", env=env, algorithm_name="s")
    meta = path / "data" / "metadata.json"
    meta.write_text(meta.read_text()[:40])
    with pytest.raises(DatasetError, match="corrupt"):
        load_dataset(path)
    import gymnasium as gym

    other = gym.spaces.Box(-1, 1, (31,), np.float32)
    write_dataset(tmp_path / "ds3", episodes[:1], dataset_name="c", env=env, algorithm_name="s")
    with pytest.raises(DatasetError, match="observation space"):
        load_transitions(tmp_path / "ds3", observation_space=other, action_space=env.action_space)
    write_dataset(tmp_path / "ds3", episodes[:1], dataset_name="d", env=env, algorithm_name="s")
    with pytest.raises(DatasetError, match="several datasets"):
        find_dataset(tmp_path / "ds3")


def test_training_seeds_avoid_heldout_validation_and_test():
    seeds = training_seeds(8990, 150)
    assert len(seeds) == 150 and len(set(seeds)) == 150
    assert not set(seeds) & (set(range(10000, 10100)) | set(range(9000, 9100)))
    assert training_seeds(19998, 4) == [19998, 19999, 21000, 21001]      # the 1000 test seeds are skipped
    assert training_seeds(29999, 2) == [29999, 30900]                     # and the extra validation seeds


def test_pkm_demos_writes_a_dataset_and_refuses_to_overwrite(tmp_path, capsys):
    from training.cli import main

    out = tmp_path / "demos"
    assert main(["demos", "--expert", "ddp-effort", "--task", "rotate-singular", "--episodes", "1",
                 "--out", str(out), "--no-progress"]) == 0
    tr = load_transitions(out)
    assert tr.n_episodes == 1 and tr.observations.shape == (150, 32)
    meta = json.loads((find_dataset(out) / "metadata.json").read_text())
    assert meta["algorithm_name"] == "planner:ddp-effort" and meta["pkm_expert"] == "ddp-effort"
    assert meta["pkm_action_mode"] == "velocity" and meta["pkm_label_clip_share"] == 0.0
    # the env spec holds the recording env's keyword arguments: the recovered env is that env
    env = recover_environment(out)
    assert env.spec.kwargs == {"task": "rotate-singular", "action_mode": "velocity", "dt": 0.01}
    assert env.unwrapped.task_spec == "rotate-singular" and env.unwrapped.action_mode == "velocity"
    env.close()
    assert main(["demos", "--expert", "ddp-effort", "--task", "rotate-singular", "--episodes", "1",
                 "--out", str(out), "--no-progress"]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["demos", "--expert", "nope", "--task", "random", "--episodes", "1", "--out",
                 str(tmp_path / "x")]) == 2


def test_pkm_demos_records_the_lookahead_observation(tmp_path):
    """--observation lookahead: the dataset's observations are the 43-entry set, equal to the env's own on
    a replay of the recorded actions, and the recovered env has that observation set."""
    from training.cli import main

    out = tmp_path / "demos"
    assert main(["demos", "--expert", "ddp-effort", "--task", "rotate-singular", "--episodes", "1",
                 "--action-mode", "acceleration", "--observation", "lookahead", "--out", str(out),
                 "--no-progress"]) == 0
    tr = load_transitions(out)
    assert tr.observations.shape == (150, 43)
    env = recover_environment(out)
    assert env.spec.kwargs["observation"] == "lookahead" and env.unwrapped.observation == "lookahead"
    obs, _ = env.reset(seed=0, options={"task": "rotate-singular"})
    np.testing.assert_array_equal(obs, tr.observations[0])
    for k in range(5):
        obs, *_ = env.step(tr.actions[k])
        np.testing.assert_array_equal(obs, tr.observations[k + 1])
    env.close()


def test_the_default_expert_is_the_optimal_planner_and_the_dataset_says_so(tmp_path):
    """pkm demos without --expert records the `optimal` planner (issue 13), named in the metadata."""
    pytest.importorskip("casadi")
    from training.cli import main

    out = tmp_path / "demos"
    assert main(["demos", "--task", "line-singular", "--episodes", "1", "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((find_dataset(out) / "metadata.json").read_text())
    assert meta["pkm_expert"] == "optimal" and meta["algorithm_name"] == "planner:optimal"
    tr = load_transitions(out)
    assert tr.n_episodes == 1 and tr.scores[0]["feasible"]          # the replayed plan is feasible in the env
    assert tr.scores[0]["min_rigidity"] > 0.72                          # above ddp-effort's 0.713 on this task


@pytest.mark.parametrize("task,options", [("random", {"task": "random", "task_seed": 123}),
                                          ("line-singular", {"task": "line-singular"})])
def test_recovered_environment_is_the_recording_env(tmp_path, task, options):
    """Minari's recover_environment gives the env of the recording: replaying the actions gives the observations."""
    import gymnasium as gym
    import minari

    kwargs = recording_kwargs(task, {"action_mode": "acceleration", "dt": 0.02})
    assert kwargs == {"task": task, "action_mode": "acceleration", "dt": 0.02}
    env = gym.make("pkm_env/Redundant3PRRR-v0", **kwargs)
    ep = run_episode(env, SineScript(0.5, 30), options["task"], options.get("task_seed"))
    path = write_dataset(tmp_path / "ds", [ep], dataset_name="script-accel", env=env, algorithm_name="script",
                         metadata={"pkm_expert": "script"})
    env.close()
    md = dataset_metadata(path)
    assert md["action_mode"] == "acceleration" and md["env_kwargs"] == kwargs and md["pkm_expert"] == "script"
    ds = minari.MinariDataset(find_dataset(path))
    rec = ds.recover_environment()
    assert rec.spec.kwargs == kwargs
    base = rec.unwrapped
    assert base.action_mode == "acceleration" and base.dt == 0.02 and base.task_spec == task
    back = next(ds.iterate_episodes())
    stored = ds.storage.get_episode_metadata([0])
    obs, _ = rec.reset(seed=0, options=next(iter(stored))["options"])
    np.testing.assert_array_equal(obs, back.observations[0])
    for k, a in enumerate(back.actions):
        obs, *_ = rec.step(a)
        np.testing.assert_array_equal(obs, back.observations[k + 1])
    rec.close()


def test_recording_kwargs_must_be_json():
    from pkm_env.params import RobotParams

    with pytest.raises(DatasetError, match="JSON"):
        recording_kwargs("random", {"robot_params": RobotParams.prototype()})
