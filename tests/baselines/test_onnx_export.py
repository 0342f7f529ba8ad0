"""``pkm export POLICY --onnx``: onnxruntime gives the project's actions to 1e-6 on 10,000 recorded observations."""

import numpy as np
import pytest

from baselines.errors import CheckpointError, OutputExistsError
from baselines.numpy_policy import load_numpy_policy
from baselines.rollout import run_episode
from training import BEST_NETWORK
from training.cli import main as pkm
from training.evaluate import make_eval_env, policy_env_kwargs

ort = pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

ZOO = "training/zoo"


def _recorded_observations(folder, n=10_000, seed=0):
    """Observations of the policy's own episodes (validation tasks) and perturbed copies of them: (n, D)."""
    policy = load_numpy_policy(folder)
    env = make_eval_env(policy_env_kwargs(folder) | {"episode_scores": None})
    obs = []
    for s in range(9000, 9010):
        obs.append(run_episode(env, policy, "random", s).observations)
    env.close()
    obs = np.concatenate(obs)
    rng = np.random.default_rng(seed)
    reps = -(-n // len(obs))
    noisy = np.repeat(obs, reps, axis=0)[:n]
    return (noisy + rng.normal(0.0, 0.05, noisy.shape)).astype(np.float32), policy


@pytest.mark.parametrize("name", [BEST_NETWORK, "ensemble-accel-optimal-horizon"])
def test_onnxruntime_gives_the_same_actions(tmp_path, name):
    folder = f"{ZOO}/{name}"
    out = tmp_path / f"{name}.onnx"
    assert pkm(["export", folder, "--onnx", str(out)]) == 0
    obs, policy = _recorded_observations(folder)
    assert obs.shape[0] == 10_000
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    got = session.run(["action"], {"observation": obs})[0]
    want = np.stack([policy.predict(o)[0] for o in obs])          # the compiled pass, one observation at a time
    batch = policy.predict(obs)[0]                                 # the numpy pass on the whole batch
    assert got.shape == (10_000, 3) and got.dtype == np.float32
    assert np.abs(got - want).max() <= 1e-6
    # the batch pass (float32 sgemm) is itself ~2e-6 from the compiled pass: the file is no further from it
    assert np.abs(got - batch).max() <= max(2e-6, 1.5 * np.abs(batch - want).max())
    assert np.abs(got).max() <= 1.0


def test_an_existing_file_is_kept_and_filters_are_refused(tmp_path):
    out = tmp_path / "p.onnx"
    out.write_bytes(b"mine")
    assert pkm(["export", f"{ZOO}/{BEST_NETWORK}", "--onnx", str(out)]) == 2
    assert out.read_bytes() == b"mine"
    from baselines.onnx_export import export_onnx

    with pytest.raises(OutputExistsError, match="exists"):
        export_onnx(f"{ZOO}/{BEST_NETWORK}", out)
    export_onnx(f"{ZOO}/{BEST_NETWORK}", out, force=True)
    assert out.read_bytes() != b"mine"
    with pytest.raises(CheckpointError):
        export_onnx(f"{ZOO}/shield-hold", tmp_path / "s.onnx")         # a filter alone: no network
