"""One judge (issue 26): a planner's own scores and the env's episode scores of its replay agree.

For every planner and 200 random tasks (seeds 30000-30199, outside every range the project names),
``pkm evaluate --planner P`` scores the plan (:func:`pkm_env.scores.score_motion` of ``PlanResult``) and
``training.evaluate`` runs :class:`baselines.planner_policy.PlannerPolicy` in the env and takes the env's
episode scores. They must agree: the feasible flag exactly, the min rigidity to 1e-9, and the env
terminates exactly when the plan leaves the stroke or the reach. The planners run with few iterations
here (the agreement is a property of how a plan is executed and judged, whatever its quality); the
1000-task test set checks it again at full settings (``training.evaluate --suite test`` files).
"""

import numpy as np
import pytest

import pkm_env
import planners
from baselines.planner_policy import PlannerPolicy
from baselines.rollout import run_episode
from pkm_env.scores import score_motion
from training.evaluate import episode_scores, make_eval_env

pytest.importorskip("casadi")

SEEDS = range(30000, 30200)
#: cheap settings of each planner (the judge does not depend on the plan's quality)
CHEAP = {"truncated": dict(maxiter=3, n_samples=12), "ikr": dict(substeps=1),
         "ddp": dict(max_iter=2, keep_stroke=False), "ddp-effort": dict(max_iter=2, max_outer=1, inner_max_iter=2),
         "optimal": dict(max_total_iter=12, guesses=("hold",)),
         "mpc": dict(max_total_iter=8, replan_iter=4, replan_every=60)}


#: the planners checked together in one test (the DDP planners track the IKR flow of the same task: one
#: flow per task, 0.45 s of the 0.6 s their three plans cost)
GROUPS = [("truncated",), ("optimal",), ("mpc",), ("ikr", "ddp", "ddp-effort")]


def _judge(robot, env, plan, task, seed):
    """None if the plan's scores and the env's episode scores of its replay agree, else what differs."""
    planner = plan.planner
    policy = PlannerPolicy(planner)                          # the plan replayed as the suites run it
    policy.plan_result = plan
    policy._cache_key = (task.task_id, task.seed, task.duration, tuple(task.X_start), tuple(task.X_end))
    ep = run_episode(env, policy, "random", seed)
    assert env.unwrapped.task is task and policy.plan_result is plan
    ps = score_motion(robot, task, plan.t, plan.zeta, plan.zetadot, plan.zetaddot, disturbance=False)
    es = episode_scores(env, ep)
    term = bool(ep.terminations[-1])
    left = not (ps.stroke_ok and ps.reachable)               # the plan leaves the stroke or the reach
    ok = es["feasible"] == ps.feasible and term == left
    if not term:                                              # a whole path: every score is the same
        ok &= abs(es["min_rigidity"] - ps.min_rigidity) <= 1e-9
        ok &= es["stroke_ok"] == ps.stroke_ok and es["speed_ok"] == ps.speed_ok
        ok &= es["singularity_crossing"] == ps.singularity_crossing
        ok &= abs(es["peak_effort_ratio"] - ps.peak_effort_ratio) <= 1e-9 * max(1.0, ps.peak_effort_ratio)
        ok &= bool(np.max(np.abs(ep.motion["zeta"] - plan.zeta)) <= 1e-12)     # the very motion (round-off)
    return None if ok else (planner, seed, bool(es["feasible"]), bool(ps.feasible), term, left,
                            es.get("min_rigidity"), ps.min_rigidity)


@pytest.mark.parametrize("group", GROUPS, ids=["+".join(g) for g in GROUPS])
def test_plan_scores_are_the_env_scores(group):
    robot = pkm_env.Robot()
    env = make_eval_env({})
    disagreements = []
    for seed in SEEDS:
        task = pkm_env.make_task("random", seed=seed, robot=robot)
        ikr = None
        for planner in group:
            options = dict(CHEAP[planner])
            if planner in ("ddp", "ddp-effort"):
                options["reference"] = ikr
            plan = planners.plan(planner, robot, task, **options)
            if planner == "ikr":                 # its own flow is the reference the DDP planners track
                ikr = dict(zip(("t", "zeta", "zetadot", "zetaddot"), plan.native), planning_time_s=0.0)
            bad = _judge(robot, env, plan, task, seed)
            if bad is not None:
                disagreements.append(bad)
    env.close()
    assert disagreements == [], disagreements
    assert len(SEEDS) >= 200
