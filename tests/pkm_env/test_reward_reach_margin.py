"""The reward term ``reach_margin``: ``-w * clip(1 - r / 1 cm, 0, 2)`` with r the smallest reach margin.

r is recomputed outside the step from the geometry (:meth:`pkm_env.Robot.reachability_margin` of the path's
pose at the step's end and the env's zeta), in both step backends, on an episode driven towards a chain's
reach limit so that the term acts and the episode ends ``unreachable``.
"""

import numpy as np
import pytest

from pkm_env import Robot
from pkm_env.envs import Redundant3PRRR
from pkm_env.envs._reward import REACH_MARGIN_BAND

W = 3.0


def _env(backend):
    if backend == "numba":
        pytest.importorskip("numba")
        from pkm_env.envs import numba_available

        if not numba_available():
            pytest.skip("numba backend disabled (PKM_ENV_BACKEND=numpy)")
    env = Redundant3PRRR(task="random", action_mode="velocity", reward_weights={"reach_margin": W})
    if backend == "numpy":
        env.unwrapped._core.backend = "numpy"
    assert env.unwrapped._core.backend == backend
    return env


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_term_is_the_band_penalty_of_the_geometric_margin(backend):
    env, robot = _env(backend), Robot()
    acted = ended_unreachable = False
    for seed in range(3):
        env.reset(seed=seed)
        task = env.unwrapped.task
        for _ in range(400):             # drive all zeta one way at full speed: a chain leaves its reach
            _, r, te, tr, info = env.step(np.ones(3, np.float32))
            core = env.unwrapped._core
            X, _, _ = task.pose(info["t"])
            margin = float(np.min(robot.reachability_margin(X, core.zeta[0])))
            want = -W * np.clip(1.0 - margin / REACH_MARGIN_BAND, 0.0, 2.0)
            assert info["reward_reach_margin"] == pytest.approx(want, abs=1e-9)
            others = sum(v for k, v in info.items() if k.startswith("reward_") and k != "reward_reach_margin")
            assert r == pytest.approx(others + info["reward_reach_margin"], abs=1e-9)
            acted |= info["reward_reach_margin"] < 0
            if te or tr:
                ended_unreachable |= info["termination_reason"] == "unreachable"
                break
    assert acted and ended_unreachable


def test_off_by_default():
    env = Redundant3PRRR(task="random", action_mode="velocity")
    env.reset(seed=0)
    for _ in range(50):
        _, _, te, tr, info = env.step(np.ones(3, np.float32))
        assert info["reward_reach_margin"] == 0.0
        if te or tr:
            break
