"""The ``"lookahead"`` and ``"horizon"`` observation sets: their entries against independent computations, both
backends."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pkm_env.envs import _core, _core_observation
from pkm_env.envs.observations import (
    GRADIENT_SCALE,
    GRADIENT_STEP,
    HORIZON_SAMPLES,
    HORIZON_SIZE,
    LOOKAHEAD_SIZE,
    OBSERVATIONS,
    horizon_bounds,
    horizon_features,
    includes,
    lookahead_bounds,
    lookahead_features,
)
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError
from pkm_env.evaluator import evaluate, quintic_path
from pkm_env.kinematics import reachability_margin, rigidity


def _drive(env, n_steps, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_steps):
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 3))
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


@pytest.mark.parametrize("mode", ["velocity", "acceleration"])
def test_lookahead_extends_the_basic_observation_and_passes_check_env(mode):
    basic = Redundant3PRRR(task="random", action_mode=mode)
    look = Redundant3PRRR(task="random", action_mode=mode, observation="lookahead")
    assert look.observation_space.shape == (43,) and basic.observation_space.shape == (32,)
    check_env(look)
    o1, _ = basic.reset(seed=5)
    o2, _ = look.reset(seed=5)
    np.testing.assert_array_equal(o1, o2[:32])
    a, b = _drive(basic, 60, 1), _drive(look, 60, 1)
    np.testing.assert_array_equal(a, b[:, :32])          # the appended entries change nothing else
    assert all(look.observation_space.contains(o) for o in b)


def test_lookahead_entries_against_the_kinematics():
    env = Redundant3PRRR(task="random", action_mode="acceleration", observation="lookahead")
    env.reset(seed=11)
    _drive(env, 40, 2)
    c = env.unwrapped._core
    feats = lookahead_features(c.params, c.zeta, c.zd, c.X0, c.dX, c.T, c.step_idx * c.dt, c.det,
                               _core.PREVIEW_TIMES, c.params.zeta_max)[0]
    t = c.step_idx[0] * c.dt
    for k, tau in enumerate(_core.PREVIEW_TIMES):
        X = quintic_path(c.X0, c.dX, c.T, np.array([[t + tau]]))[0][0, 0]
        z = np.clip(c.zeta[0] + c.zd[0] * tau, -c.params.zeta_max, c.params.zeta_max)
        assert abs(feats[k]) == pytest.approx(float(rigidity(c.params, X, z)), abs=1e-9)
        assert feats[4 + k] == pytest.approx(reachability_margin(c.params, X, z).min() / 0.1, abs=1e-9)
    X = quintic_path(c.X0, c.dX, c.T, np.array([[t]]))[0][0, 0]
    h = 1e-6
    for j in range(3):                     # a central difference of the SVD-checked rigidity, 1000x finer
        e = np.eye(3)[j] * h
        fd = (rigidity(c.params, X, c.zeta[0] + e) - rigidity(c.params, X, c.zeta[0] - e)) / (2 * h) * GRADIENT_SCALE
        assert feats[8 + j] == pytest.approx(float(fd), rel=0.05, abs=2e-3)
    lo, hi = lookahead_bounds()
    obs = env.unwrapped._core.observation()[0, 32:]
    np.testing.assert_allclose(obs, np.clip(feats, lo, hi), rtol=1e-6, atol=1e-6)


def _lookahead_reference(c):
    return lookahead_features(c.params, c.zeta, c.zd, c.X0, c.dX, c.T, c.step_idx * c.dt, c.det, _core.PREVIEW_TIMES,
                              c.params.zeta_max), lookahead_bounds(), slice(32, 43)


def _horizon_reference(c):
    return horizon_features(c.params, c.zeta, c.X0, c.dX, c.T, c.step_idx * c.dt, c.det), horizon_bounds(), \
        slice(43, 49)


@pytest.mark.parametrize("observation,reference,seeds", [("lookahead", _lookahead_reference, (3, 0)),
                                                         ("horizon", _horizon_reference, (4, 1))])
def test_numba_equals_numpy(observation, reference, seeds):
    if not _core.numba_available():
        pytest.skip("numba backend not installed")
    venv = Redundant3PRRRVectorEnv(16, task="random", action_mode="acceleration", observation=observation,
                                   autoreset_mode="same_step")
    venv.reset(seed=seeds[0])
    rng = np.random.default_rng(seeds[1])
    for _ in range(40):
        obs, *_ = venv.step(rng.uniform(-1, 1, (16, 3)))
        ref, (lo, hi), part = reference(venv._core)
        np.testing.assert_allclose(obs[:, part], np.clip(np.nan_to_num(ref), lo, hi), atol=1e-5)


def test_unknown_observation_set_is_a_clear_error():
    with pytest.raises(InvalidInputError, match="observation"):
        Redundant3PRRR(observation="full")
    with pytest.raises(InvalidInputError, match="observation"):
        Redundant3PRRRVectorEnv(2, observation=3)
    with pytest.raises(InvalidInputError, match="observation"):
        includes("full", "basic")


def test_includes_follows_the_extension_chain_and_matches_the_space_sizes():
    size = {o: Redundant3PRRR(observation=o).observation_space.shape[0] for o in OBSERVATIONS}
    assert size == {"basic": _core.OBS_SIZE, "lookahead": _core.OBS_SIZE + LOOKAHEAD_SIZE,
                    "horizon": _core.OBS_SIZE + LOOKAHEAD_SIZE + HORIZON_SIZE}
    for o in OBSERVATIONS:
        for part in OBSERVATIONS:          # a set holds another's entries exactly when it is at least as long
            assert includes(o, part) == (size[o] >= size[part]), (o, part)


# ------------------------------------------------------------------ the "horizon" set
def test_horizon_extends_the_lookahead_observation_and_passes_check_env():
    look = Redundant3PRRR(task="random", action_mode="acceleration", observation="lookahead")
    hor = Redundant3PRRR(task="random", action_mode="acceleration", observation="horizon")
    assert hor.observation_space.shape == (43 + HORIZON_SIZE,)
    check_env(hor)
    o1, _ = look.reset(seed=7)
    o2, _ = hor.reset(seed=7)
    np.testing.assert_array_equal(o1, o2[:43])
    a, b = _drive(look, 80, 3), _drive(hor, 80, 3)
    np.testing.assert_array_equal(a, b[:, :43])          # the appended entries change nothing else
    assert all(hor.observation_space.contains(o) for o in b)


def _horizon_reference(c, i):
    """The worst pose of the rest of the path at env ``i``'s zeta, by the SVD-checked kinematics, pose by pose."""
    t = c.step_idx[i] * c.dt
    times = t + max(c.T[i] - t, 0.0) * np.arange(1, HORIZON_SAMPLES + 1) / HORIZON_SAMPLES
    X = quintic_path(c.X0[i:i + 1], c.dX[i:i + 1], c.T[i:i + 1], times[None, :])[0][0]      # (M, 3)
    sign_now = np.sign(c.det[i])
    signed = []
    for Xk in X:
        if reachability_margin(c.params, Xk, c.zeta[i]).min() < 0:
            signed.append(0.0)
            continue
        ev = evaluate(c.params, Xk, np.zeros(3), np.zeros(3), c.zeta[i], np.zeros(3), np.zeros(3))
        signed.append(float(rigidity(c.params, Xk, c.zeta[i])) * float(np.sign(ev.det) * sign_now or 1.0))
    k = int(np.argmin(signed))
    return signed[k], times[k] - t, X[k]


def test_horizon_entries_against_the_kinematics():
    env = Redundant3PRRR(task="random", action_mode="acceleration", observation="horizon")
    checked = 0
    for seed in range(6):
        env.reset(seed=20 + seed)
        _drive(env, 25 + 10 * seed, seed)
        c = env.unwrapped._core
        feats = horizon_features(c.params, c.zeta, c.X0, c.dX, c.T, c.step_idx * c.dt, c.det)[0]
        kw, tw, Xw = _horizon_reference(c, 0)
        assert feats[0] == pytest.approx(kw, abs=1e-9)
        assert feats[1] == pytest.approx(tw, abs=1e-12)
        assert feats[2] == pytest.approx(reachability_margin(c.params, Xw, c.zeta[0]).min() / 0.1, abs=1e-9)
        if kw > 0.05:                       # the SVD-checked rigidity: the same 1 mm step, and the slope itself
            for j in range(3):
                e = np.eye(3)[j]
                one_sided = (rigidity(c.params, Xw, c.zeta[0] + GRADIENT_STEP * e) - kw) / GRADIENT_STEP
                assert feats[3 + j] == pytest.approx(float(one_sided) * GRADIENT_SCALE, abs=1e-8)
                h = 1e-6
                fd = (rigidity(c.params, Xw, c.zeta[0] + h * e) - rigidity(c.params, Xw, c.zeta[0] - h * e)) / (2 * h)
                assert feats[3 + j] == pytest.approx(float(fd) * GRADIENT_SCALE, rel=0.1, abs=5e-3)
            checked += 1
        lo, hi = horizon_bounds()
        np.testing.assert_allclose(c.observation()[0, 43:], np.clip(feats, lo, hi), rtol=1e-6, atol=1e-6)
    assert checked >= 3


@pytest.mark.parametrize("bounds", [lookahead_bounds(), horizon_bounds()], ids=["lookahead", "horizon"])
def test_appended_entries_are_clipped_with_nan_and_inf_mapped_as_nan_to_num_would(bounds):
    """The per-step clean-up of the appended entries equals NumPy's ``clip(nan_to_num(x, nan=0))``."""
    lo, hi = bounds
    x = np.random.default_rng(1).normal(0.0, 4.0, (64, lo.size))
    x.flat[::7], x.flat[::11], x.flat[::13] = np.nan, np.inf, -np.inf
    out = _core_observation._bounded(x, lo, hi)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, np.clip(np.nan_to_num(x, nan=0.0), lo, hi).astype(np.float32))
