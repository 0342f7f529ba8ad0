"""Plans from a mid-episode state (``plan(..., start=State(t, zeta, zetadot))``) and the ``mpc`` planner."""

import gymnasium as gym
import numpy as np
import pytest

import pkm_env
import planners
from baselines.planner_policy import PlannerPolicy
from baselines.rollout import run_episode
from pkm_env.errors import InvalidInputError
from pkm_env.execution import State
from pkm_env.scores import score_motion

pytest.importorskip("casadi")

DT = 0.01


def _env_state_after(task_id, actions, k):
    """The env's state after the first ``k`` of ``actions`` (its own numbers, not a model of them)."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task=task_id, episode_scores="exact")
    env.reset(seed=0)
    for a in actions[:k]:
        env.step(a)
    core = env.unwrapped._core
    return env, State(k * DT, core.zeta[0].copy(), core.zd[0].copy())


@pytest.mark.parametrize("planner", ["optimal", "ddp-effort"])
def test_a_mid_episode_plan_keeps_the_limits_from_that_state(planned, planner):
    """Run the env 40 steps on a motion that is not the planner's (the ddp plan, speeding), plan the rest
    from the env's state, continue the env with the plan: the env executes the plan's motion, and both
    judges find the rest feasible."""
    robot, task, other = planned("ddp", "line-singular")
    env, state = _env_state_after("line-singular", other.actions, 40)
    assert np.any(state.zetadot != 0.0)
    res = planners.plan(planner, robot, task, start=state)
    assert res.success and res.start.t == pytest.approx(0.4) and res.t[0] == pytest.approx(0.4)
    assert len(res.actions) == 110
    rest = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False,
                        start_time=0.4)
    assert rest.feasible and rest.stroke_ok and rest.speed_ok and rest.peak_effort_ratio <= 1.0
    np.testing.assert_allclose(res.zeta[0], state.zeta, atol=1e-15)
    np.testing.assert_allclose(res.zetadot[0], state.zetadot, atol=1e-15)
    for a in res.actions:
        _, _, terminated, truncated, info = env.step(a)
        assert not terminated
    assert truncated
    t, zeta, _, _ = env.unwrapped.motion()
    after = t >= 0.4 - 1e-9
    assert np.abs(zeta[after] - res.zeta).max() < 1e-12                 # the env performed the plan's motion
    env.close()


def test_start_state_errors_name_the_entry(robot):
    task = pkm_env.make_task("rotate-singular", robot=robot)
    with pytest.raises(InvalidInputError, match="start.zetadot"):
        planners.plan("optimal", robot, task, start=State(0.3, task.start_zeta, [0.5, 0.0, 0.0]))
    with pytest.raises(InvalidInputError, match="start.zeta"):
        planners.plan("ddp-effort", robot, task, start=State(0.3, [0.0, 0.31, 0.0], np.zeros(3)))
    with pytest.raises(InvalidInputError, match="start.t"):
        planners.plan("optimal", robot, task, start=State(0.305, task.start_zeta, np.zeros(3)))
    with pytest.raises(InvalidInputError, match="plans from rest"):
        planners.plan("ikr", robot, task, start=State(0.3, task.start_zeta, np.zeros(3)))


def test_mpc_closes_the_loop_and_keeps_the_first_plan(planned):
    """``mpc`` re-plans from the states it reaches and keeps only certified re-plans that are at least as
    rigid as the plan in force: feasible and at least as rigid as ``optimal``; its closed loop in the env
    (re-planning from the measured states) performs the same motion."""
    robot, task, opt = planned("optimal", "line-singular")
    res = planners.plan("mpc", robot, task)
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    s_opt = score_motion(robot, task, opt.t, opt.zeta, opt.zetadot, opt.zetaddot, disturbance=False)
    assert res.success and s.feasible and s.min_rigidity >= s_opt.min_rigidity - 1e-12
    d = res.diagnostics
    assert d["plans"] >= 10 and d["log"][0]["step"] == 0 and all(e["step"] % 10 == 0 for e in d["log"])
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="line-singular", episode_scores="exact")
    policy = PlannerPolicy("mpc")
    ep = run_episode(env, policy, "line-singular")
    np.testing.assert_array_equal(ep.actions, res.actions)
    assert policy.controller.plans == d["plans"]
    env.close()


def test_mpc_starts_no_replan_where_its_plan_has_left_the_reach():
    """A first plan that fails and leaves the reach (a two-iteration plan from the held start on task seed
    30122): the env ends the episode there, and ``plan("mpc")``, which runs on past it on its model, starts
    no re-plan from the unreachable state (which ``start=`` refuses) but logs it as skipped."""
    robot = pkm_env.Robot()
    task = pkm_env.make_task("random", seed=30122, robot=robot)
    cheap = dict(max_total_iter=4, replan_iter=2, replan_every=95, guesses=("hold",))
    res = planners.plan("mpc", robot, task, **cheap)
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    assert not res.success and not s.reachable
    (skipped,) = [e for e in res.diagnostics["log"] if "skipped" in e]
    assert skipped["step"] == 95 and "cannot close" in skipped["skipped"] and not skipped["accepted"]
    state = State(0.95, res.zeta[950], res.zetadot[950])
    with pytest.raises(pkm_env.UnreachableError, match="start.zeta"):
        planners.plan("optimal", robot, task, start=state)
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="random", episode_scores="exact")
    ep = run_episode(env, PlannerPolicy("mpc", **cheap), "random", 30122)
    assert ep.terminations[-1] and len(ep.actions) < 95
    np.testing.assert_array_equal(ep.actions, res.actions[:len(ep.actions)])
    env.close()
