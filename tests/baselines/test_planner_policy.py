import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from baselines.planner_policy import PlannerPolicy
from baselines.rollout import run_episode
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion


def test_replayed_plan_is_the_plan(robot):
    """The env's motion under the replayed ddp-effort plan is the plan's motion (one judge); so are its scores."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")   # 1 ms record
    policy = PlannerPolicy("ddp-effort")
    ep = run_episode(env, policy, "rotate-singular")
    p = policy.plan_result
    assert ep.truncations[-1] and not ep.terminations.any() and len(ep) == 150
    np.testing.assert_array_equal(ep.actions, p.actions)                       # the plan's own actions
    np.testing.assert_allclose(ep.motion["t"], p.t)
    assert np.abs(ep.motion["zeta"] - p.zeta).max() < 1e-12                    # [m]: round-off only
    assert np.abs(ep.motion["zetadot"] - p.zetadot).max() < 1e-12
    plan_scores = score_motion(robot, env.unwrapped.task, p.t, p.zeta, p.zetadot, p.zetaddot,
                               disturbance=False).as_dict()
    env_scores = ep.final_info["episode_scores"]
    assert env_scores["feasible"] == plan_scores["feasible"]
    assert env_scores["peak_effort_ratio"] == pytest.approx(plan_scores["peak_effort_ratio"], rel=1e-9)
    assert env_scores["min_rigidity"] == pytest.approx(plan_scores["min_rigidity"], abs=1e-9)
    # the planner's own 1 ms motion, which the actions replay at 10 ms steps, stays within 0.1 mm of it
    assert np.abs(p.native.zeta - p.zeta).max() < 1e-4
    # a reset onto the same task replays the kept plan
    plan_before = policy.plan_result
    run_episode(env, policy, "rotate-singular")
    assert policy.plan_result is plan_before
    env.close()


def test_tracking_term_steers_back_to_the_plan(expert_episodes):
    policy, episodes = expert_episodes
    clean, noisy = episodes[0], episodes[1]
    # with noise the executed actions differ from the labels, and the labels differ from the clean replay
    assert np.abs(noisy.actions - noisy.labels).max() > 0.01
    zeta_clean = clean.observations[:, :3]
    zeta_noisy = noisy.observations[:, :3]
    assert np.abs(zeta_noisy - zeta_clean).max() < 0.05       # stays near the plan (zeta / zeta_max units)


def test_bad_arguments():
    with pytest.raises(InvalidInputError, match="unknown planner"):
        PlannerPolicy("nope")
    with pytest.raises(InvalidInputError, match="tracking_time_s"):
        PlannerPolicy("ikr", tracking_time_s=0.001)
    with pytest.raises(RuntimeError, match="before reset"):
        PlannerPolicy("ikr").predict(np.zeros(32))


def test_acceleration_mode_labels_replay_the_plan(robot, expert_episodes):
    """In action_mode="acceleration" the labels reproduce the planner's motion (no label clipped here)."""
    planned, _ = expert_episodes                  # the ddp-effort plan of rotate-singular (planned once)
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact",
                   action_mode="acceleration")
    policy = PlannerPolicy("ddp-effort", action_mode="acceleration")
    policy.plan_result, policy._cache_key = planned.plan_result, planned._cache_key   # no second planning
    ep = run_episode(env, policy, "rotate-singular")
    p = policy.plan_result
    assert ep.truncations[-1] and not ep.terminations.any() and len(ep) == 150
    assert len(policy.clipped_history) == 150 and policy.label_clip_share == 0.0
    np.testing.assert_allclose(ep.motion["t"], p.t)
    assert np.abs(ep.motion["zeta"] - p.zeta).max() < 1e-4                     # [m]: within 0.1 mm
    # the same motion as the velocity-mode replay (the acceleration (v_plan(t_k+1) - v_k) / dt of its ramp)
    venv = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")
    vpol = PlannerPolicy("ddp-effort")
    vpol.plan_result, vpol._cache_key = p, planned._cache_key
    vep = run_episode(venv, vpol, "rotate-singular")
    assert np.abs(ep.motion["zeta"] - vep.motion["zeta"]).max() < 1e-6
    assert np.abs(ep.motion["zetadot"] - vep.motion["zetadot"]).max() < 1e-5
    plan_scores = score_motion(robot, env.unwrapped.task, p.t, p.zeta, p.zetadot, p.zetaddot,
                               disturbance=False).as_dict()
    assert ep.final_info["episode_scores"]["feasible"] == plan_scores["feasible"]
    assert ep.final_info["episode_scores"]["min_rigidity"] == pytest.approx(plan_scores["min_rigidity"], abs=0.01)
    env.close()
    venv.close()


def test_acceleration_mode_clips_labels_beyond_the_interval(expert_episodes):
    """A plan asking more than the interval allows: the label is the bound and the step is counted as clipped."""
    planned, _ = expert_episodes
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores=None,
                   action_mode="acceleration")
    policy = PlannerPolicy("ddp-effort", action_mode="acceleration")
    p = planned.plan_result
    fast = dataclasses.replace(p, zetadot=p.zetadot + 0.05)      # 5 cm/s faster at once: 5 m/s^2
    policy.plan_result, policy._cache_key = fast, planned._cache_key
    obs, _ = env.reset(seed=0)
    policy.reset(env.unwrapped.task)
    action, _ = policy.predict(obs)
    assert policy.clipped_history == [3]
    np.testing.assert_array_equal(action, [1.0, 1.0, 1.0])
    env.close()


def test_bad_action_mode():
    with pytest.raises(InvalidInputError, match="action_mode"):
        PlannerPolicy("ikr", action_mode="torque")
