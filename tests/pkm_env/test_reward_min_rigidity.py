"""The reward term ``min_rigidity``: the fall of the episode's running minimum rigidity, paid step by step.

Its sum over an episode must equal ``-w * (kappa_inv(start) - min_rigidity)``, with the start's rigidity
from the robot model and the episode's minimum from ``pkm_env.scores.score_motion`` of the 1 ms record
(the exact scores), both computed outside the step.
"""

import numpy as np
import pytest

from pkm_env import Robot
from pkm_env.envs import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv

W = 2.5


def _need_numba():
    pytest.importorskip("numba")
    from pkm_env.envs import numba_available

    if not numba_available():
        pytest.skip("numba backend disabled (PKM_ENV_BACKEND=numpy)")


def _episode(backend, action_mode, seed):
    env = Redundant3PRRR(task="random", action_mode=action_mode, episode_scores="exact",
                         reward_weights={"min_rigidity": W})
    if backend == "numpy":
        env.unwrapped._core.backend = "numpy"
    assert env.unwrapped._core.backend == backend
    env.reset(seed=seed)
    task = env.unwrapped.task
    rng = np.random.default_rng(seed)
    terms, rewards, total_other = [], [], []
    while True:
        _, r, te, tr, info = env.step(rng.uniform(-0.6, 0.6, 3).astype(np.float32) if action_mode == "acceleration"
                                      else np.clip(info_v(env) + rng.normal(0, 0.05, 3), -1, 1).astype(np.float32))
        terms.append(info["reward_min_rigidity"])
        rewards.append(r)
        total_other.append(sum(v for k, v in info.items() if k.startswith("reward_") and k != "reward_min_rigidity"))
        if te or tr:
            return task, np.array(terms), np.array(rewards), np.array(total_other), te, info


def info_v(env):
    core = env.unwrapped._core
    return core.zd[0] / core.vmax


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("action_mode", ["acceleration", "velocity"])
def test_the_sum_is_the_fall_of_the_minimum_rigidity(backend, action_mode):
    if backend == "numba":
        _need_numba()
    task, terms, rewards, others, terminated, info = _episode(backend, action_mode, seed=7)
    assert not terminated
    kappa0 = float(Robot().rigidity(task.X_start, task.start_zeta))
    m = info["episode_scores"]["min_rigidity"]
    assert np.all(terms <= 0.0)
    assert terms.sum() == pytest.approx(-W * (kappa0 - m), abs=1e-9)
    np.testing.assert_allclose(rewards, others + terms, rtol=0, atol=1e-12)     # the reward includes it


def test_backends_and_vector_env_agree_and_the_default_is_off():
    _need_numba()
    _, t_nb, r_nb, _, _, _ = _episode("numba", "acceleration", seed=3)
    _, t_np, r_np, _, _, _ = _episode("numpy", "acceleration", seed=3)
    np.testing.assert_allclose(t_nb, t_np, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r_nb, r_np, rtol=0, atol=1e-8)
    venv = Redundant3PRRRVectorEnv(4, task="random", action_mode="acceleration", reward_weights={"min_rigidity": W})
    venv.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1, 1, (30, 4, 3))
    drops = [venv.step(a)[4]["reward_min_rigidity"] for a in acts]
    assert np.all(np.array(drops) <= 0) and np.any(np.array(drops) < 0)
    env = Redundant3PRRR(task="random")                 # default weights: the term is 0, the reward unchanged
    env.reset(seed=1)
    for _ in range(20):
        info = env.step(np.full(3, 0.5, np.float32))[4]
        assert info["reward_min_rigidity"] == 0.0
