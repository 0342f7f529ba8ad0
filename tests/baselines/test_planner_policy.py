import gymnasium as gym
import numpy as np
import pytest

from baselines.planner_policy import PlannerPolicy
from baselines.rollout import run_episode
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion


def test_replayed_plan_is_the_plan(robot):
    """The env's motion under the replayed ddp-effort plan equals the plan; so do its scores."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")   # 1 ms record
    policy = PlannerPolicy("ddp-effort")
    ep = run_episode(env, policy, "rotate-singular")
    p = policy.plan_result
    assert ep.truncations[-1] and not ep.terminations.any() and len(ep) == 150
    np.testing.assert_allclose(ep.motion["t"], p.t)
    assert np.abs(ep.motion["zeta"] - p.zeta).max() < 1e-4                     # [m]: within 0.1 mm
    plan_scores = score_motion(robot, env.unwrapped.task, p.t, p.zeta, p.zetadot, p.zetaddot,
                               disturbance=False).as_dict()
    env_scores = ep.final_info["episode_scores"]
    assert env_scores["feasible"] == plan_scores["feasible"]
    assert env_scores["peak_effort_ratio"] == pytest.approx(plan_scores["peak_effort_ratio"], rel=0.05)
    assert env_scores["min_rigidity"] == pytest.approx(plan_scores["min_rigidity"], abs=0.01)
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
