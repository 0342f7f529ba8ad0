"""ShieldedEnv: the env behind the lookahead shield as a filter (shielded RL)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from baselines.rollout import run_episode
from baselines.shield import LookaheadShield
from baselines.shielded_env import ShieldedEnv
from pkm_env.envs import register_envs
from pkm_env.errors import InvalidInputError

register_envs()
RECKLESS = np.array([1.0, -1.0, 1.0], np.float32)


def _env(**kw):
    kw.setdefault("episode_scores", None)
    return gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", **kw)


class Constant:
    """A policy commanding the same velocities at every step."""

    def __init__(self, action):
        self.action = np.asarray(action, np.float32)

    def predict(self, obs, deterministic=True):
        return self.action.copy(), None


def _rollout(env, action):
    env.reset(seed=0)
    n = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(action)
        n += 1
        if terminated or truncated:
            return obs, terminated, info, n


def test_reckless_constant_action_leaves_the_stroke_without_the_shield():
    """The control experiment: full speed on two guides terminates the plain env (stroke or unreachable)."""
    _, terminated, info, n = _rollout(_env(), RECKLESS)
    assert terminated and n < 150


def test_reckless_constant_action_never_terminates_behind_the_shield():
    env = ShieldedEnv(_env())
    obs, terminated, info, n = _rollout(env, RECKLESS)
    assert not terminated and n == 150                       # the whole benchmark path
    assert np.abs(env.unwrapped._core.zeta[0]).max() <= env.unwrapped.robot.params.zeta_max
    assert env.shield.replaced > 0 and env.shield.steps == 150


def test_executes_what_the_shield_around_the_same_policy_commands():
    """Stepping the wrapper with a constant proposal = rolling LookaheadShield(constant) on the plain env."""
    plain = _env(episode_scores="fast")
    ep = run_episode(plain, LookaheadShield(Constant(RECKLESS)), "rotate-singular")
    env = ShieldedEnv(_env(episode_scores="fast"))
    obs, _ = env.reset(options={"task": "rotate-singular"})
    executed, replaced = [], []
    for _ in range(len(ep)):
        obs, reward, terminated, truncated, info = env.step(RECKLESS)
        executed.append(info["shield_action"])
        replaced.append(info["shield_replaced"])
    np.testing.assert_array_equal(np.asarray(executed), ep.actions)
    np.testing.assert_array_equal(obs, ep.observations[-1])
    assert truncated and all(replaced)                        # full speed is never safe for 0.2 s here
    gentle = np.zeros(3, np.float32)                          # hold still: passes where it is safe
    env.reset(options={"task": "rotate-singular"})
    flags = []
    for _ in range(150):
        *_, info = env.step(gentle)
        flags.append(info["shield_replaced"])
        if not info["shield_replaced"]:
            np.testing.assert_array_equal(info["shield_action"], gentle)
    assert not all(flags)


def test_replace_penalty_is_added_to_the_reward():
    a, b = ShieldedEnv(_env()), ShieldedEnv(_env(), replace_penalty=0.5)
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(40):
        _, ra, *_, ia = a.step(RECKLESS)
        _, rb, *_, ib = b.step(RECKLESS)
        assert ib["shield_replaced"] == ia["shield_replaced"]
        assert rb == pytest.approx(ra - 0.5 * ia["shield_replaced"])
        assert ib["reward_shield"] == -0.5 * ia["shield_replaced"]


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_check_env_passes():
    check_env(ShieldedEnv(_env()), skip_render_check=True)


def test_bad_input():
    with pytest.raises(InvalidInputError, match="replace_penalty"):
        ShieldedEnv(_env(), replace_penalty=-1.0)
    env = ShieldedEnv(_env())
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(RECKLESS)
    env.reset(seed=0)
    with pytest.raises(InvalidInputError, match="action"):
        env.step(np.array([np.nan, 0.0, 0.0]))
