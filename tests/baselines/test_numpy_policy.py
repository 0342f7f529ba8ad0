"""The torch-free copy of a shipped policy acts exactly like the SB3 model it was exported from."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from baselines import errors as berrors
from baselines import policies
from baselines.numpy_policy import ACTOR_FILE, NumpyPolicy, export_actor, load_numpy_policy

ZOO = Path(__file__).resolve().parents[2] / "training" / "zoo"
# folders with weights (a shield folder holds only meta.json and names its base policy)
FOLDERS = sorted(p for p in ZOO.iterdir() if (p / "policy.zip").is_file()) if ZOO.is_dir() else []


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_shipped_numpy_copy_equals_the_sb3_model(folder):
    pytest.importorskip("stable_baselines3")
    sb3_policy = policies.load_policy(folder)
    numpy_policy = load_numpy_policy(folder)
    rng = np.random.default_rng(0)
    low, high = sb3_policy.observation_space.low, sb3_policy.observation_space.high
    obs = rng.uniform(np.maximum(low, -2.0), np.minimum(high, 2.0), size=(64,) + low.shape).astype(np.float32)
    # the SB3 model's own predict, not the numpy forward pass that the SavedPolicy also uses
    z = sb3_policy.normalizer.normalize(obs)
    ref = np.mean([sb3_policy.model.predict(z, deterministic=True)[0]]
                  + [m.predict(z, deterministic=True)[0] for m in sb3_policy.members], axis=0)
    if sb3_policy.guard is not None:
        ref = sb3_policy.guard(obs, ref)
    got, _ = numpy_policy.predict(obs)
    np.testing.assert_allclose(got, ref, atol=2e-5)
    assert numpy_policy.predict(obs[0])[0].shape == sb3_policy.action_space.shape
    for policy in (sb3_policy, numpy_policy):          # one observation at a time: the bound compiled pass
        one = np.stack([policy.predict(o)[0] for o in obs[:16]])
        assert one.dtype == np.float32
        np.testing.assert_allclose(one, ref[:16], atol=2e-5)
        with pytest.raises(berrors.CheckpointError, match="expects observations of shape"):
            policy.predict(obs[0, :-1])


def test_load_policy_falls_back_to_numpy_without_sb3(tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    src = FOLDERS[0]
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    export_actor(policies.load_policy(dst))

    def missing(module, extra):
        raise berrors.MissingExtraError(f"{module} is needed here: pip install 'pkm-env[{extra}]'")

    monkeypatch.setattr(policies, "require", missing)
    pol = policies.load_policy(dst)
    assert isinstance(pol, NumpyPolicy)
    with pytest.raises(berrors.CheckpointError, match="deterministic"):
        pol.predict(np.zeros(pol.observation_space.shape, np.float32), deterministic=False)
    (dst / ACTOR_FILE).unlink()
    with pytest.raises(berrors.MissingExtraError, match="pip install"):
        policies.load_policy(dst)


def test_corrupt_actor_file_is_a_clear_error(tmp_path):
    src = FOLDERS[0]
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    (dst / ACTOR_FILE).write_bytes(b"not an npz")
    with pytest.raises(berrors.CheckpointError, match="actor.npz"):
        load_numpy_policy(dst)


def test_one_observation_takes_the_bound_compiled_pass_of_the_action_rule():
    """``predict`` of one observation = :func:`mean_actor_action` to the bit, through the pass bound at load."""
    pytest.importorskip("numba")
    from baselines.actors import mean_actor_action
    from pkm_env.envs import compiled_backend_active

    if not compiled_backend_active():
        pytest.skip("PKM_ENV_BACKEND=numpy: no compiled pass")

    folder = ZOO / "ensemble-accel-optimal-horizon"            # two members: the stacked pass
    pol = load_numpy_policy(folder)
    assert pol._single is not None and pol.stacked is not None
    rng = np.random.default_rng(3)
    low, high = pol.observation_space.low, pol.observation_space.high
    for o in rng.uniform(np.maximum(low, -2.0), np.minimum(high, 2.0), size=(32,) + low.shape).astype(np.float32):
        np.testing.assert_array_equal(pol.predict(o)[0], mean_actor_action(pol.actors, pol.stacked, pol.normalizer, o))
