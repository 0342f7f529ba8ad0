"""The compiled single-observation forward pass of the numpy actors equals the numpy one."""

import numpy as np
import pytest

pytest.importorskip("numba")
from baselines._mlp_nb import fast_tanh  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.policies import NumpyActor, StackedActors, single_action  # noqa: E402


def _actor(rng, widths=(32, 64, 64, 3), act="Tanh"):
    layers = []
    for i, (n_in, n_out) in enumerate(zip(widths[:-1], widths[1:])):
        W = rng.normal(0, 1.0 / np.sqrt(n_in), (n_out, n_in)).astype(np.float32)
        b = rng.normal(0, 0.1, n_out).astype(np.float32)
        layers.append((W, b, act if i < len(widths) - 2 else "Identity"))
    return NumpyActor(layers, False, -np.ones(3, np.float32), np.ones(3, np.float32))


def test_fast_tanh_is_within_float32_round_off_of_numpy():
    x = np.linspace(-20, 20, 400_001)
    assert np.max(np.abs(fast_tanh(x) - np.tanh(x))) < 3e-7
    small = np.geomspace(1e-9, 1e-3, 1000)
    assert np.max(np.abs(fast_tanh(small) / np.tanh(small) - 1)) < 3e-7


@pytest.mark.parametrize("act", ["Tanh", "ReLU"])
def test_compiled_pass_equals_numpy_for_single_actors_and_ensembles(act):
    rng = np.random.default_rng(0)
    actors = [_actor(rng, act=act) for _ in range(3)]
    stacked = StackedActors.build(actors)
    assert actors[0]._one is not None and stacked._one is not None
    obs = rng.normal(0, 2.0, (50, 32)).astype(np.float32)
    for model in (actors[0], stacked):
        batch = model(obs)                                   # (n, D): the numpy pass
        single = np.stack([model(o) for o in obs])           # (D,): the compiled pass
        np.testing.assert_allclose(single, batch, rtol=0, atol=2e-6)
        assert single.dtype == np.float32
        assert np.any(np.abs(batch) == 1.0) or np.all(np.abs(batch) < 1.0)   # clipped to the bounds
    norm = ObsNormalizer(rng.normal(size=32), rng.uniform(0.5, 2.0, size=32), clip=3.0)
    raw = rng.normal(0, 3.0, 32).astype(np.float32)
    np.testing.assert_allclose(single_action(stacked, norm, raw), stacked(norm.normalize(raw[None]))[0], atol=2e-6)
    assert single_action(stacked, norm, raw[None]) is None   # several observations: the caller uses numpy


def test_activation_pass_of_a_layer_is_the_elementwise_activation_to_the_bit():
    """With identity weights a layer's output is act(h + b): tanh as :func:`fast_tanh`, ReLU as max(., 0)."""
    from baselines._mlp_nb import _layer

    rng = np.random.default_rng(1)
    K, n = 3, 77                                          # odd width: the vector loop and its remainder
    W = np.broadcast_to(np.eye(n, dtype=np.float32), (K, n, n)).copy()
    b = rng.normal(0, 1.0, (K, 1, n)).astype(np.float32)
    h = (rng.normal(0, 4.0, (K, n)) * rng.choice([1e-6, 1.0, 10.0], (K, n))).astype(np.float32)
    h[0, :4] = [0.0, -0.0, 50.0, -50.0]                   # zeros and both saturated ends
    pre = h + b[:, 0]                                     # exact: the other terms of each dot product are 0
    tanh = _layer(h, W, b, 1)
    assert tanh.dtype == np.float32
    np.testing.assert_array_equal(tanh, fast_tanh(pre.astype(np.float64)).astype(np.float32))
    assert np.max(np.abs(tanh - np.tanh(pre))) < 3e-7
    np.testing.assert_array_equal(_layer(h, W, b, 2), np.maximum(pre, 0.0))
    np.testing.assert_array_equal(_layer(h, W, b, 0), pre)


def _fused_layer():
    """The earlier ``_layer``, compiled: activation per output inside the dot loop, numba's default
    (checked-division) error model, scalar, one output at a time."""
    from numba import njit

    from baselines._mlp_nb import _tanh

    @njit(fastmath=True)
    def fused(h, W, b, act):
        K, n_out, n_in = W.shape
        out = np.empty((K, n_out), np.float32)
        for k in range(K):
            for j in range(n_out):
                acc = np.float32(0.0)
                for i in range(n_in):
                    acc += W[k, j, i] * h[k, i]
                v = acc + b[k, 0, j]
                if act == 1:
                    v = np.float32(_tanh(np.float64(v)))
                elif act == 2:
                    v = max(v, np.float32(0.0))
                out[k, j] = v
        return out

    return fused


def test_layer_gives_the_bits_of_the_fused_scalar_kernel_it_replaced():
    """The split (vectorised) activation loop of ``_dense`` = the earlier kernel, which applied it per output
    in the dot loop, for stacked members through ``_layer``."""
    from baselines._mlp_nb import _layer

    fused = _fused_layer()
    rng = np.random.default_rng(2)
    for K, n_out, n_in in [(1, 256, 49), (2, 256, 256), (5, 128, 128), (3, 3, 256)]:
        W = rng.normal(0, 1.0 / np.sqrt(n_in), (K, n_out, n_in)).astype(np.float32)
        b = rng.normal(0, 0.3, (K, 1, n_out)).astype(np.float32)
        for _ in range(20):
            h = rng.normal(0, 2.0, (K, n_in)).astype(np.float32)
            for act in (0, 1, 2):
                np.testing.assert_array_equal(_layer(h, W, b, act), fused(h, W, b, act))


@pytest.mark.parametrize("members", [1, 2, 3])
def test_packed_pass_gives_the_bits_of_the_stacked_fused_layers(members):
    """``policy_packed`` (members one by one into reused buffers) = the earlier pass: the stacked members
    through the fused kernel layer by layer, clipped, summed over members in order and divided by K
    (float32, as numpy does it), for the shipped widths (49 -> 256 -> 256 -> 3)."""
    from baselines._mlp_nb import pack_policy, policy_packed

    fused = _fused_layer()
    rng = np.random.default_rng(4)
    K, D, H, A = members, 49, 256, 3
    Ws = [rng.normal(0, 1.0 / np.sqrt(n_in), (K, n_out, n_in)).astype(np.float32)
          for n_in, n_out in ((D, H), (H, H), (H, A))]
    bs = [rng.normal(0, 0.3, (K, 1, n)).astype(np.float32) for n in (H, H, A)]
    low, high = -np.ones(A, np.float32), np.ones(A, np.float32)
    mean, std = rng.normal(size=D), rng.uniform(0.5, 2.0, size=D)
    packed = pack_policy(mean, std, 5.0, Ws[0], bs[0], 1, Ws[1], bs[1], 1, Ws[2], bs[2], 0, low, high)
    for _ in range(30):
        raw = (rng.normal(0, 3.0, D) * rng.choice([1.0, 10.0], D)).astype(np.float32)
        x = np.clip((raw.astype(np.float64) - mean) / std, -5.0, 5.0).astype(np.float32)
        h = np.repeat(x[None], K, axis=0)
        for W, b, act in zip(Ws, bs, (1, 1, 0)):
            h = fused(h, W, b, act)
        want = np.zeros(A, np.float32)
        for k in range(K):
            want += np.clip(h[k], low, high)
        want /= np.float32(K)
        np.testing.assert_array_equal(policy_packed(raw, *packed), want)


@pytest.mark.parametrize("members", [1, 3])
def test_packed_call_gives_the_bits_of_the_unpacked_one(members):
    """What a policy's ``predict`` binds (:func:`compiled_single_call`, packed) = :func:`single_action`, bit for bit."""
    from baselines._mlp_nb import pack_policy
    from baselines.actors import compiled_single_call

    rng = np.random.default_rng(3)
    actors = [_actor(rng, widths=(49, 96, 80, 3)) for _ in range(members)]
    stacked = StackedActors.build(actors) if members > 1 else None
    norm = ObsNormalizer(rng.normal(size=49), rng.uniform(0.5, 2.0, size=49), clip=4.0)
    fn, args = compiled_single_call(actors, stacked, norm)
    assert len(args) == 3 and fn.__name__ == "policy_packed"
    model = stacked if members > 1 else actors[0]
    for _ in range(50):
        raw = (rng.normal(0, 3.0, 49) * rng.choice([1.0, 10.0], 49)).astype(np.float32)   # some clipped inputs
        np.testing.assert_array_equal(fn(raw, *args), single_action(model, norm, raw))
    W1, b1, a1, W2, *rest = model._one[2]                  # the unpacked arguments (after the stats)
    with pytest.raises(ValueError, match="inconsistent layer shapes"):
        pack_policy(*norm.float64_stats, W1, b1, a1, W2[:, :, :-1], *rest)
