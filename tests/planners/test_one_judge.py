"""One judge (issue 26): a planner's own scores and the env's episode scores of its replay agree.

For every planner and 200 random tasks (the 200 shortest of seeds 30000-30999, outside every range the
project names: the judge does not depend on the path's length, and short paths keep the test cheap),
``pkm evaluate --planner P`` scores the plan (:func:`pkm_env.scores.score_motion` of ``PlanResult``) and
``training.evaluate`` runs :class:`baselines.planner_policy.PlannerPolicy` in the env and takes the env's
episode scores. They must agree: the feasible flag exactly, the min rigidity to 1e-9, and the env
terminates exactly when the plan leaves the stroke or the reach. The planners run with few iterations
here (the agreement is a property of how a plan is executed and judged, whatever its quality; the DDP
planners track the start held instead of the IKR flow); the 1000-task test set checks it again at full
settings (``training.evaluate --suite test`` files). Each planner's tasks are split in four parts, so that
``pytest -n 2`` balances them over its workers.
"""

import functools

import numpy as np
import pytest

import pkm_env
import planners
from baselines.planner_policy import PlannerPolicy
from baselines.rollout import run_episode
from pkm_env.scores import score_motion
from training.evaluate import episode_scores, make_eval_env

pytest.importorskip("casadi")

@functools.cache
def _shortest(pool=range(30000, 31000), n=200):
    robot = pkm_env.Robot()
    durations = np.array([pkm_env.make_task("random", seed=s, robot=robot).duration for s in pool])
    return tuple(sorted(int(pool[i]) for i in np.argsort(durations, kind="stable")[:n]))


def _part(i: int) -> tuple:
    """The seeds of part ``i`` (0-3) of the 200 (made when a test first asks, not at collection)."""
    return _shortest()[50 * i:50 * i + 50]
#: cheap settings of each planner (the judge does not depend on the plan's quality)
CHEAP = {"truncated": dict(maxiter=3, n_samples=12, starts=np.zeros((1, 6))), "ikr": dict(substeps=1),
         "ddp": dict(max_iter=2, keep_stroke=False), "ddp-effort": dict(max_iter=2, max_outer=1, inner_max_iter=2),
         "optimal": dict(max_total_iter=6, guesses=("hold",)),
         "mpc": dict(max_total_iter=4, replan_iter=2, replan_every=95,      # one re-plan on every task (>= 1.0 s)
                     guesses=("hold",))}


#: the planners checked together in one test (ddp and ddp-effort track the same reference)
GROUPS = [("truncated",), ("optimal",), ("mpc",), ("ikr",), ("ddp", "ddp-effort")]


def _held_start(task) -> dict:
    """The reference motion "zeta held at ``task.start_zeta``" at 1 ms: a cheap reference for the DDP planners."""
    t = task.sample_times()
    zeta = np.tile(np.asarray(task.start_zeta, float), (t.size, 1))
    return dict(t=t, zeta=zeta, zetadot=0 * zeta, zetaddot=0 * zeta, planning_time_s=0.0)


def _judge(robot, env, plan, task, seed):
    """None if the plan's scores and the env's episode scores of its replay agree, else what differs."""
    planner = plan.planner
    # the plan replayed as the suites run it; "mpc" re-plans in closed loop, with the plan's own settings
    policy = PlannerPolicy(planner, **(CHEAP[planner] if planner in planners.CLOSED_LOOP else {}))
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


@pytest.mark.parametrize("part", range(4), ids=[f"tasks-{50 * i}-{50 * i + 49}" for i in range(4)])
@pytest.mark.parametrize("group", GROUPS, ids=["+".join(g) for g in GROUPS])
def test_plan_scores_are_the_env_scores(group, part):
    robot = pkm_env.Robot()
    env = make_eval_env({})
    disagreements, steps = [], []
    for seed in _part(part):
        task = pkm_env.make_task("random", seed=seed, robot=robot)
        steps.append(round(task.duration / env.unwrapped.dt))
        for planner in group:
            options = dict(CHEAP[planner])
            if planner in ("ddp", "ddp-effort"):
                options["reference"] = _held_start(task)
            plan = planners.plan(planner, robot, task, **options)
            bad = _judge(robot, env, plan, task, seed)
            if bad is not None:
                disagreements.append(bad)
    env.close()
    assert disagreements == [], disagreements
    seeds = _shortest()
    assert len(seeds) == 200 and len(set(seeds)) == 200 and sum(len(_part(i)) for i in range(4)) == 200
    if "mpc" in group:                                  # the closed loop re-planned at least once on every task
        assert min(steps) > CHEAP["mpc"]["replan_every"]
