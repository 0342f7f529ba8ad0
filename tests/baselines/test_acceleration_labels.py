"""Acceleration-mode labels: the inverse of the env's action map, and the interval the env itself uses."""

import gymnasium as gym
import numpy as np
import pytest

from baselines.acceleration_labels import AccelerationLabeler, inverse_map_action
from pkm_env.envs.action_modes import Interval, map_action


def _intervals(rng, n):
    a, b = rng.normal(0.0, 1.0, (2, n, 3))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    lo[: n // 4] = np.abs(lo[: n // 4]) + 0.1          # intervals without 0: the pivot is a bound
    hi[: n // 4] = lo[: n // 4] + np.abs(hi[: n // 4])
    return Interval(lo, hi)


def test_inverse_of_the_action_map_round_trips():
    rng = np.random.default_rng(0)
    interval = _intervals(rng, 400)
    action = rng.uniform(-1.0, 1.0, (400, 3))
    acc = map_action(action, interval)
    label = inverse_map_action(acc, interval)
    assert not label.clipped.any()
    # the action's acceleration is reproduced (the action itself too, except on a side of zero width)
    np.testing.assert_allclose(map_action(label.action, interval), acc, atol=1e-12)
    lo, hi = interval
    pivot = np.clip(0.0, lo, hi)
    wide = np.where(action >= 0, hi - pivot, pivot - lo) > 0
    np.testing.assert_allclose(label.action[wide], action[wide], atol=1e-12)
    # the zero action maps to the pivot and back
    np.testing.assert_allclose(inverse_map_action(pivot, interval).action, 0.0, atol=0)


def test_outside_the_interval_the_label_is_the_nearest_bound_and_flagged():
    interval = Interval(np.array([-1.0, 0.5, -2.0]), np.array([2.0, 1.5, -0.5]))
    label = inverse_map_action(np.array([3.0, 0.0, -3.0]), interval)
    np.testing.assert_array_equal(label.action, [1.0, -1.0, -1.0])
    np.testing.assert_array_equal(label.clipped, [True, True, True])
    inside = inverse_map_action(np.array([2.0, 1.5, -2.0]), interval)      # on the bounds: not clipped
    np.testing.assert_array_equal(inside.action, [1.0, 1.0, -1.0])
    assert not inside.clipped.any()
    # a side of zero width: anything beyond the pivot is that bound
    flat = Interval(np.array([-1.0]), np.array([0.0]))
    np.testing.assert_array_equal(inverse_map_action(np.array([0.3]), flat).action, [1.0])
    assert inverse_map_action(np.array([0.3]), flat).clipped[0]


@pytest.mark.parametrize("task, force_margin", [("rotate-singular", None), ("line-singular", None),
                                                ("line-singular", 0.15)])
def test_labeler_interval_is_the_envs(task, force_margin):
    """Random actions through the env: its executed accelerations equal map_action on the labeler's interval."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task=task, action_mode="acceleration", episode_scores=None,
                   force_margin=force_margin)
    base = env.unwrapped
    labeler = AccelerationLabeler(base.robot.params, base.dt, base.force_margin)
    p = base.robot.params
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=0)
    for k in range(60):
        state = base.get_state()
        interval = labeler.interval(base.task, k, state["zeta"], state["zd"])
        action = rng.uniform(-1.0, 1.0, 3)
        obs, _, terminated, truncated, _ = env.step(action)
        executed = (base.get_state()["zd"] - state["zd"]) / base.dt
        np.testing.assert_allclose(executed, map_action(action, interval), rtol=1e-9, atol=1e-9)
        # the label of the executed acceleration executes it again (the action itself where the side is wide)
        label = labeler.label(executed, base.task, k, state["zeta"], state["zd"])
        assert not label.clipped.any()
        np.testing.assert_allclose(map_action(label.action, interval), executed, rtol=1e-9, atol=1e-9)
        assert not (terminated or truncated)
        assert np.all(np.abs(obs[3:6] * p.zeta_speed_limit - state["zd"] - executed * base.dt) < 1e-6)
    env.close()


def test_labeler_batch_equals_the_loop():
    import pkm_env

    robot = pkm_env.Robot()
    labeler = AccelerationLabeler(robot.params, 0.01)
    task = pkm_env.make_task("random", seed=5)
    rng = np.random.default_rng(2)
    k = np.array([0, 3, 40, 99])
    zeta = np.asarray(task.start_zeta) + rng.normal(0.0, 0.01, (4, 3))
    zd = rng.normal(0.0, 0.05, (4, 3))
    acc = rng.normal(0.0, 1.0, (4, 3))
    batch = labeler.label(acc, task, k, zeta, zd)
    for i in range(4):
        one = labeler.label(acc[i], task, int(k[i]), zeta[i], zd[i])
        np.testing.assert_allclose(batch.action[i], one.action, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(batch.clipped[i], one.clipped)
