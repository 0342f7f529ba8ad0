"""int16 weights per output row: the rounding, the compiled pass that reads them, and ``training.ship --int16``."""

import json
import shutil

import numpy as np
import pytest

from baselines.errors import CheckpointError
from baselines.int16_weights import INT16_STEPS, quantize_rows
from baselines.normalization import ObsNormalizer

ZOO = "training/zoo"


def test_each_weight_moves_by_at_most_half_its_rows_step_and_grid_weights_give_back_their_steps():
    rng = np.random.default_rng(0)
    W = (rng.standard_normal((2, 64, 40)) * rng.uniform(1e-3, 1.0, (2, 64, 1))).astype(np.float32)
    W[1, 5] = 0.0                                                           # a row of zeros
    Q, s = quantize_rows(W)
    assert Q.dtype == np.int16 and Q.shape == W.shape and s.dtype == np.float32 and s.shape == (2, 64)
    np.testing.assert_allclose(s, np.where(np.abs(W).max(-1) > 0, np.abs(W).max(-1), 1.0) / INT16_STEPS, rtol=1e-6)
    assert np.abs(Q).max() == INT16_STEPS and np.all(Q[1, 5] == 0)
    moved = np.abs(Q.astype(np.float64) * s[..., None] - W)
    assert np.all(moved <= 0.5 * s[..., None] * (1 + 1e-9))
    grid = Q.astype(np.float32) * s[..., None]                              # the values a shipped network stores
    Q2, s2 = quantize_rows(grid)
    np.testing.assert_array_equal(Q2, Q)
    np.testing.assert_allclose(s2, s, rtol=3e-7)
    for bad in (np.array([1.0, 2.0]), np.array([[1.0, np.nan]])):
        with pytest.raises(ValueError, match="finite"):
            quantize_rows(bad)


def _grid_actor(rng, act, widths=(32, 64, 64, 3)):
    from baselines.actors import NumpyActor

    layers = []
    for i, (n_in, n_out) in enumerate(zip(widths[:-1], widths[1:])):
        Q, s = quantize_rows(rng.normal(0, 1.0 / np.sqrt(n_in), (n_out, n_in)).astype(np.float32))
        layers.append((Q.astype(np.float32) * s[:, None], rng.normal(0, 0.1, n_out).astype(np.float32),
                       act if i < len(widths) - 2 else "Identity"))
    return NumpyActor(layers, False, -np.ones(3, np.float32), np.ones(3, np.float32))


@pytest.mark.parametrize("act", ["Tanh", "ReLU"])
@pytest.mark.parametrize("members", [1, 3])
def test_the_int16_pass_equals_the_float32_pass_on_grid_weights(act, members):
    pytest.importorskip("numba")
    from baselines import _mlp_nb
    from baselines.actors import StackedActors, compiled_single_call, mean_actor_action

    rng = np.random.default_rng(1)
    actors = [_grid_actor(rng, act) for _ in range(members)]
    stacked = StackedActors.build(actors) if members > 1 else None
    norm = ObsNormalizer(rng.normal(0, 1, 32), rng.uniform(0.5, 2.0, 32) ** 2)
    fn, args = compiled_single_call(actors, stacked, norm, "int16-rows")
    assert fn is _mlp_nb.policy_packed_int16 and args[0].dtype == np.int16
    assert args[0].nbytes * 2 == sum(a.layers[i][0].nbytes for a in actors for i in range(3))   # half the bytes
    f32, f32_args = compiled_single_call(actors, stacked, norm)
    raw = rng.normal(0, 3.0, (200, 32)).astype(np.float32)
    got = np.stack([fn(o, *args) for o in raw])
    numpy_pass = mean_actor_action(actors, stacked, norm, raw)                # the batch: numpy, float32 weights
    np.testing.assert_allclose(got, np.stack([f32(o, *f32_args) for o in raw]), rtol=0, atol=2e-6)
    np.testing.assert_allclose(got, numpy_pass, rtol=0, atol=3e-6)
    assert got.dtype == np.float32 and np.any(got != np.stack([f32(o, *f32_args) for o in raw]))  # its own arithmetic


def test_weights_off_the_grid_and_unknown_formats_are_refused():
    pytest.importorskip("numba")
    from baselines.actors import NumpyActor, compiled_single_call

    rng = np.random.default_rng(2)
    layers = [(rng.normal(0, 0.2, (8, 6)).astype(np.float32), np.zeros(8, np.float32), "Tanh"),
              (rng.normal(0, 0.2, (8, 8)).astype(np.float32), np.zeros(8, np.float32), "Tanh"),
              (rng.normal(0, 0.2, (3, 8)).astype(np.float32), np.zeros(3, np.float32), "Identity")]
    actor = NumpyActor(layers, False, -np.ones(3, np.float32), np.ones(3, np.float32))
    norm = ObsNormalizer(np.zeros(6), np.ones(6))
    with pytest.raises(CheckpointError, match="x: meta.json says weight_format 'int16-rows', but layer 1's weights are "
                                              "not on an int16 grid"):
        compiled_single_call([actor], None, norm, "int16-rows", where="x")
    with pytest.raises(CheckpointError, match="weight_format must be one of float32, int16-rows, got 'int8'"):
        compiled_single_call([actor], None, norm, "int8")


@pytest.mark.parametrize("loader", ["load_policy", "load_numpy_policy"])
def test_a_folder_that_claims_int16_weights_it_does_not_have_is_refused_by_name(tmp_path, loader):
    pytest.importorskip("numba")
    if loader == "load_policy":
        pytest.importorskip("stable_baselines3")
        from baselines.policies import load_policy as load
    else:
        from baselines.numpy_policy import load_numpy_policy as load
    folder = tmp_path / "float32-net"
    shutil.copytree(f"{ZOO}/dagger-replan-robust", folder)
    meta = json.loads((folder / "meta.json").read_text())
    for fmt, match in (("int16-rows", "says weight_format 'int16-rows', but layer 1"), ("bf16", "got 'bf16'")):
        (folder / "meta.json").write_text(json.dumps(meta | {"weight_format": fmt}))
        with pytest.raises(CheckpointError, match=f"policy folder '{folder}'.*{match}"):
            load(folder)


def _state(policy):
    return [(name, w.numpy()) for name, w in policy.model.policy.state_dict().items()]


@pytest.mark.parametrize("name", ["dagger-replan-robust", "BEST_NETWORK"])
def test_ship_int16_rounds_the_actor_of_the_saved_model_and_nothing_else(tmp_path, name):
    """A float32 network's actor weights move to their grid (by at most half a step); a network already shipped
    with --int16 (the best network) is not changed by a second rounding."""
    pytest.importorskip("stable_baselines3")
    from baselines import _mlp_nb
    from baselines.policies import load_policy
    from training import BEST_NETWORK, ship

    name = BEST_NETWORK if name == "BEST_NETWORK" else name
    src = tmp_path / "src"
    shutil.copytree(f"{ZOO}/{name}", src)
    out = tmp_path / "out"
    out.mkdir()
    ship._round_to_int16(out, src)
    shutil.copy2(src / "obs_norm.npz", out / "obs_norm.npz")
    meta = json.loads((src / "meta.json").read_text())
    (out / "meta.json").write_text(json.dumps(meta | {"weight_format": "int16-rows"}))
    rounded = load_policy(out)
    already = meta.get("weight_format") == "int16-rows"
    moved = 0
    for (key, w0), (_, w1) in zip(_state(load_policy(src)), _state(rounded)):
        if key.startswith(("mlp_extractor.policy_net", "action_net")) and key.endswith("weight"):
            Q, s = quantize_rows(w1)
            np.testing.assert_array_equal(Q.astype(np.float32) * s[:, None], w1)        # on the grid
            assert np.all(np.abs(w1 - w0) <= 0.502 * s[:, None])         # half a step (+ half an ulp: float32)
            assert np.array_equal(w1, w0) == already
            moved += 1
        else:                                                       # biases, the value network: untouched
            np.testing.assert_array_equal(w1, w0)
    assert moved == 3
    assert rounded._single[0] is _mlp_nb.policy_packed_int16
    with pytest.raises(SystemExit):
        ship.main([str(src), "--name", "x", "--int16", "--shield", "--zoo", str(tmp_path / "zoo")])
    assert not (tmp_path / "zoo").exists()
