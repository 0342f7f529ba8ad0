"""The ``"lookahead"`` observation set: its entries against independent computations, both backends."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pkm_env.envs import _core
from pkm_env.envs.observations import GRADIENT_SCALE, lookahead_bounds, lookahead_features
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError
from pkm_env.evaluator import quintic_path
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


def test_lookahead_numba_equals_numpy():
    if not _core.numba_available():
        pytest.skip("numba backend not installed")
    venv = Redundant3PRRRVectorEnv(16, task="random", action_mode="acceleration", observation="lookahead",
                                   autoreset_mode="same_step")
    venv.reset(seed=3)
    rng = np.random.default_rng(0)
    lo, hi = lookahead_bounds()
    for _ in range(40):
        obs, *_ = venv.step(rng.uniform(-1, 1, (16, 3)))
        c = venv._core
        ref = lookahead_features(c.params, c.zeta, c.zd, c.X0, c.dX, c.T, c.step_idx * c.dt, c.det,
                                 _core.PREVIEW_TIMES, c.params.zeta_max)
        np.testing.assert_allclose(obs[:, 32:], np.clip(np.nan_to_num(ref), lo, hi), atol=1e-5)


def test_unknown_observation_set_is_a_clear_error():
    with pytest.raises(InvalidInputError, match="observation"):
        Redundant3PRRR(observation="full")
    with pytest.raises(InvalidInputError, match="observation"):
        Redundant3PRRRVectorEnv(2, observation=3)
