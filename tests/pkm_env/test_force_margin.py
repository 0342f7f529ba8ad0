"""The acceleration mode's ``force_margin``: validated, and the executed zeta forces keep it (inverse dynamics)."""

import gymnasium as gym
import numpy as np
import pytest

from pkm_env.envs import ENV_ID
from pkm_env.envs.action_modes import FORCE_MARGIN
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError

from .helpers import episode_record


@pytest.mark.parametrize("bad", [-0.01, 0.51, float("nan"), "0.1", True, [0.1]])
def test_bad_margin_names_the_argument_and_the_range(bad):
    for make in (lambda: gym.make(ENV_ID, action_mode="acceleration", force_margin=bad),
                 lambda: Redundant3PRRRVectorEnv(2, action_mode="acceleration", force_margin=bad)):
        with pytest.raises(InvalidInputError, match=r"force_margin.*\[0, 0\.5\]"):
            make()


def test_margin_needs_the_acceleration_mode():
    with pytest.raises(InvalidInputError, match="force_margin applies to action_mode='acceleration'"):
        gym.make(ENV_ID, force_margin=0.1)
    assert gym.make(ENV_ID, force_margin=FORCE_MARGIN).unwrapped.force_margin == FORCE_MARGIN   # the default: ok


def test_default_margin_is_the_same_env():
    """``force_margin=None`` and the explicit default give bitwise the same episode."""
    rollouts = []
    for fm in (None, FORCE_MARGIN):
        env = gym.make(ENV_ID, task="random", action_mode="acceleration", force_margin=fm)
        obs, _ = env.reset(seed=3)
        rng, out = np.random.default_rng(0), [obs]
        for _ in range(50):
            out.append(env.step(rng.uniform(-1, 1, 3))[0])
        rollouts.append(np.array(out))
    np.testing.assert_array_equal(*rollouts)


def test_executed_forces_keep_the_margin():
    """Random actions at ``force_margin=0.2``: the 1 ms record's zeta forces by ``Robot.inverse_dynamics`` stay
    below (1 - 0.2 + FORCE_MARGIN) of the limit where the step was not flagged (the default margin covers the
    interpolation within a step), and some come near it (the margin binds)."""
    margin = 0.2
    env = Redundant3PRRR(task="random", episode_scores="exact", action_mode="acceleration", force_margin=margin)
    robot, limit = env.robot, env.robot.params.effort_limit_array[3:]
    rng = np.random.default_rng(7)
    peak, checked = 0.0, 0
    for ep in range(4):         # the actions at the interval's bounds: the extremes
        _, r = episode_record(env, lambda: rng.choice([-1.0, 1.0], 3), ep)
        keep = r["keep"]
        F = robot.inverse_dynamics(*(r[k][keep] for k in ("X", "Xd", "Xdd", "zeta", "zd", "zdd")))[:, 3:]
        ratio = np.abs(F) / limit
        assert np.all(ratio <= 1.0 - margin + FORCE_MARGIN)
        peak, checked = max(peak, float(ratio.max())), checked + int(keep.sum())
    assert checked > 2000
    assert peak > 1.0 - margin - 0.05
