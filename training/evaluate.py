"""Evaluate a policy (saved folder or planner name) through the env on task suites, and write ``eval.json``.

``python -m training.evaluate training/zoo/bc-ddp --suite heldout --out training/zoo/bc-ddp/eval.json --force``

Suites: ``heldout`` = the 100 held-out ``random`` tasks (seeds 10000-10099) plus ``rotate-singular`` and
``line-singular``; ``validation`` = ``random`` seeds 9000-9099 (used during training, never for the
shipped numbers); ``benchmarks`` = the two benchmark tasks; ``test`` = the 1000 test tasks 20000-20999;
``robust`` = the first 200 test tasks (``--n``) x 5 true robots (``--robots``, robot seeds 0..4) drawn
with ``--model-error`` (default 0.1, :mod:`pkm_env.model_error`), with the paper's disturbance study.
Each task's entry holds the env's final SPEC scores plus ``terminated``, ``steps`` and the policy's
compute: ``inference_time_s`` (all its ``predict`` calls) and ``reset_time_s`` (planning, for a planner
policy); a filtered policy's entry adds ``filter_overrides`` and ``override_rate`` (:func:`filter_counts`).
A task's entry is reproduced by
``pkm evaluate --planner PATH --task ID [--seed S] --json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from baselines.parallel import add_fan_out_arguments, fan_out, fan_out_options
from baselines.planner_policy import PlannerPolicy, planner_spec
from baselines.policies import load_policy
from baselines.rollout import run_episode
from baselines.shield import HoldPolicy, LookaheadShield
from baselines.verified_fallback import FALLBACK_PREFIX, VerifiedFallback
from pkm_env.envs import register_envs
from pkm_env.envs.action_modes import check_force_margin
from pkm_env.envs.realism import REALISM_KWARGS
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion
from pkm_env.tasks import HELDOUT_SEEDS, TEST_SEEDS, VALIDATION_EXTRA_SEEDS, VALIDATION_SEEDS

__all__ = ["SUITES", "suite_tasks", "make_eval_env", "filter_counts", "evaluate_task", "evaluate_policy",
           "evaluate_suite", "evaluation_task", "summarise", "resolve_policy", "policy_env_kwargs",
           "trained_env_kwargs", "planner_spec",
           "policy_task_scores", "main"]

SUITES = ("heldout", "validation", "benchmarks", "test", "robust")
#: the robust suite's defaults: test tasks, true robots per task, relative model error
ROBUST_TASKS, ROBUST_ROBOTS, ROBUST_MODEL_ERROR = 200, 5, 0.1


def suite_tasks(suite: str, n: int | None = None, *, robots: int = ROBUST_ROBOTS) -> list:
    """``[(task_id, seed), ...]`` of a suite (the first ``n`` random tasks if ``n`` is given).

    ``validation``: the first ``n`` (default 100, 0 to 1000) of the validation seeds 9000-9099 followed by
    30000-30899 (:data:`pkm_env.tasks.VALIDATION_EXTRA_SEEDS`). ``robust``: ``[(task_id, seed, robot_seed),
    ...]``, the first ``n`` (default 200) test tasks, each with the robot seeds ``0 .. robots - 1`` (task-major).
    """
    bench = [("rotate-singular", None), ("line-singular", None)]
    if suite == "heldout":
        seeds = list(HELDOUT_SEEDS)[:n]
        return [("random", s) for s in seeds] + bench
    if suite == "validation":
        seeds = list(VALIDATION_SEEDS) + list(VALIDATION_EXTRA_SEEDS)
        if n is not None and (isinstance(n, bool) or not (isinstance(n, (int, np.integer)) and 0 <= n <= len(seeds))):
            raise InvalidInputError(f"the validation suite has {len(seeds)} tasks: n (eval_episodes) must be an "
                                    f"integer in [0, {len(seeds)}], got {n!r}")
        return [("random", s) for s in seeds[:len(VALIDATION_SEEDS) if n is None else n]]
    if suite == "benchmarks":
        return bench
    if suite == "test":                 # the large test set: random tasks only (the benchmarks are in heldout)
        return [("random", s) for s in list(TEST_SEEDS)[:n]]
    if suite == "robust":
        if not (isinstance(robots, int) and robots >= 1):
            raise InvalidInputError(f"robots must be an integer >= 1, got {robots!r}")
        return [("random", s, k) for s in list(TEST_SEEDS)[:ROBUST_TASKS if n is None else n] for k in range(robots)]
    raise InvalidInputError(f"unknown suite {suite!r}; valid: {', '.join(SUITES)}")


def make_eval_env(env_kwargs: dict | None = None):
    """A single ``pkm_env/Redundant3PRRR-v0`` with ``env_kwargs`` (``episode_scores="exact"`` unless given)."""
    import gymnasium as gym

    register_envs()

    kw = dict(env_kwargs or {})
    kw.setdefault("episode_scores", "exact")     # the 1 ms record: exact scores and Episode.motion
    return gym.make("pkm_env/Redundant3PRRR-v0", **kw)


def resolve_policy(spec: str, *, env=None, env_kwargs: dict | None = None):
    """A policy object from a planner spec, ``shield:hold``, a policy folder or ``fallback:FOLDER``.

    A planner spec: a name (``ddp``, ...) or a name with options (``optimal:rho_effort=0.89``, :func:`planner_spec`).

    ``env_kwargs``: the settings of the env the policy will run in; a planner's commands follow their
    ``action_mode`` and ``dt`` (default: the env's defaults, velocity mode at 10 ms).

    ``fallback:FOLDER``: the folder's policy behind :class:`~baselines.verified_fallback.VerifiedFallback`;
    ``fallback:hold`` the fallback around :class:`~baselines.shield.HoldPolicy` (the filter alone).
    """
    planner = planner_spec(spec)
    if planner is not None:
        kw = env_kwargs or {}
        return PlannerPolicy(planner[0], action_mode=kw.get("action_mode", "velocity"), dt=float(kw.get("dt", 0.01)),
                             force_margin=kw.get("force_margin"), **planner[1])
    if spec == "shield:hold":                 # the lookahead shield alone (the ablation of a shielded policy)
        return LookaheadShield(HoldPolicy())
    if spec == FALLBACK_PREFIX + "hold":      # the verified fallback alone: proposals that hold the velocity
        policy = VerifiedFallback(HoldPolicy())
        policy.name = spec
    elif spec.startswith(FALLBACK_PREFIX):
        policy = VerifiedFallback(load_policy(spec[len(FALLBACK_PREFIX):], env=env))
    else:
        policy = load_policy(spec, env=env)
    if isinstance(policy, VerifiedFallback):        # in an env with a model error: open loop on its model
        policy.strict = not any(k in (env_kwargs or {}) for k in REALISM_KWARGS)
    return policy


def episode_scores(env, ep, *, disturbance: bool = False) -> dict:
    """SPEC scores of a finished episode.

    The env's final ``episode_scores``, or, after a termination, :func:`pkm_env.scores.score_motion` of the
    env's record (extrapolated to the end of the path) with ``feasible`` forced to False.
    """
    if not ep.terminations[-1] and "episode_scores" in ep.final_info:
        return dict(ep.final_info["episode_scores"])
    if ep.motion is None:
        return {"feasible": False}
    m = ep.motion
    with np.errstate(all="ignore"):
        base = env.unwrapped
        scores = score_motion(getattr(base, "true_robot", base.robot), base.task, m["t"], m["zeta"], m["zetadot"],
                              m["zetaddot"], disturbance=bool(disturbance)).as_dict()
    scores["feasible"] = False
    return scores


def filter_counts(policy) -> tuple[int, int] | None:
    """``(overridden, steps)``: the cumulative counters of a model-based filter, or None for an unfiltered policy.

    A filter (:class:`baselines.shield.LookaheadShield`, a verified fallback) counts the control steps it
    saw (``steps``) and those where the command it sent differed from its base policy's own command
    (``overridden``; a filter without it is read through ``fallback_steps``, the steps a verified
    fallback executed an older plan, else ``replaced``, the steps where it intervened). The difference
    of two readings around an episode gives that episode's overrides.
    """
    steps = getattr(policy, "steps", None)
    over = None
    for name in ("overridden", "fallback_steps", "replaced"):
        over = getattr(policy, name, None)
        if over is not None:
            break
    if not (isinstance(steps, int) and isinstance(over, int)):
        return None
    return over, steps


def evaluate_task(env, policy, task_id: str, seed: int | None = None, robot_seed: int | None = None) -> dict:
    """Run ``policy`` on one task and return its entry (scores, termination, compute).

    ``robot_seed``: the episode's true robot in an env made with ``model_error`` (the entry keeps it).

    For a filtered policy (:func:`filter_counts`) the entry adds ``filter_overrides`` (steps where the
    filter's command differed from its base policy's) and ``override_rate`` (their share of the steps),
    and, for a filter that also counts ``replaced`` (the lookahead shield), ``filter_interventions``
    (steps where it found the base policy's command unsafe; it may still have sent it).
    """
    before = filter_counts(policy)
    replaced_before = getattr(policy, "replaced", None) if before is not None else None
    ep = run_episode(env, policy, task_id, seed, robot_seed=robot_seed)
    final = ep.final_info
    scores = episode_scores(env, ep)
    terminated = bool(ep.terminations[-1])
    out = {"task_id": task_id, "seed": seed, **scores, "terminated": terminated,
           "termination_reason": final.get("termination_reason", "") if terminated else "",
           "steps": len(ep), "inference_time_s": ep.inference_time_s,
           "inference_time_per_step_s": ep.inference_time_s / max(len(ep), 1), "reset_time_s": ep.reset_time_s,
           "episode_return": float(np.sum(ep.rewards))}
    out["success"] = bool(scores.get("feasible", False)) and not terminated
    if robot_seed is not None:
        out["robot_seed"] = int(robot_seed)
    after = filter_counts(policy)
    if before is not None and after is not None:
        n_over, n_steps = after[0] - before[0], after[1] - before[1]
        out["filter_overrides"] = int(n_over)
        out["override_rate"] = n_over / n_steps if n_steps > 0 else math.nan
        if isinstance(replaced_before, int):       # the lookahead shield: steps where it intervened at all
            out["filter_interventions"] = int(getattr(policy, "replaced") - replaced_before)
    if callable(getattr(type(policy), "episode_report", None)):     # a filter's counters (the verified fallback)
        out.update(policy.episode_report())
    return out


def summarise(entries: list) -> dict:
    """Aggregate per-task entries: per group (``random``, each benchmark id) rates and means.

    ``mean_min_rigidity`` and ``mean_mean_rigidity`` count a terminated episode as 0 (it did not do the
    task); ``mean_min_rigidity_of_successes`` averages over the successful episodes only. A filtered
    policy's group adds ``override_rate``: overridden steps / steps over the group's episodes.
    """
    groups: dict[str, list] = {}
    for e in entries:
        groups.setdefault(e["task_id"], []).append(e)
    out = {}
    for g, es in groups.items():
        def mean(k, es=es, zero_if_failed=False):
            if zero_if_failed:       # a terminated or unscored episode counts as rigidity 0
                v = [float(e[k]) if (not e["terminated"] and e.get(k) is not None and math.isfinite(float(e[k])))
                     else 0.0 for e in es]
            else:
                v = [float(e[k]) for e in es if k in e and e[k] is not None and math.isfinite(float(e[k]))]
            return float(np.mean(v)) if v else math.nan
        out[g] = {"n": len(es), "success_rate": float(np.mean([e["success"] for e in es])),
                  "feasible_rate": float(np.mean([bool(e.get("feasible", False)) for e in es])),
                  "terminated_rate": float(np.mean([e["terminated"] for e in es])),
                  "mean_min_rigidity": mean("min_rigidity", zero_if_failed=True),
                  "mean_mean_rigidity": mean("mean_rigidity", zero_if_failed=True),
                  "mean_min_rigidity_of_successes": float(np.mean([e["min_rigidity"] for e in es if e["success"]]))
                  if any(e["success"] for e in es) else math.nan,
                  "mean_peak_effort_ratio": mean("peak_effort_ratio"),
                  "median_peak_effort_ratio": float(np.median([e.get("peak_effort_ratio", math.inf) for e in es])),
                  "mean_compute_s_per_task": mean("compute_s"),
                  "mean_inference_time_per_step_s": mean("inference_time_per_step_s")}
        if any("override_rate" in e for e in es):         # a filtered policy: the share of overridden steps
            steps = sum(e["steps"] for e in es if "filter_overrides" in e)
            out[g]["override_rate"] = (sum(e["filter_overrides"] for e in es if "filter_overrides" in e) / steps
                                       if steps else math.nan)
        if all("fallback_steps" in e for e in es):      # the verified fallback: the share of steps it acted
            steps = max(sum(e["steps"] for e in es), 1)
            out[g].update(fallback_share=float(sum(e["fallback_steps"] for e in es) / steps),
                          unverified_share=float(sum(e["unverified_steps"] for e in es) / steps),
                          mean_planner_calls=float(np.mean([e["planner_calls"] for e in es])))
    return out


#: per worker process: ``(policy, env)`` per ``(policy spec, env kwargs)``, reused from task to task
_WORKER_CACHE: dict = {}


def evaluation_task(spec: dict) -> dict:
    """One task's entry (:func:`evaluate_task` plus ``compute_s``): the fan-out unit of :func:`evaluate_policy`.

    ``spec``: ``policy`` (a planner name, ``shield:hold`` or a saved policy folder), ``env_kwargs``,
    ``task_id``, ``seed``. The policy and the env are built once per worker process.
    """
    key = repr((spec["policy"], sorted(spec["env_kwargs"].items())))
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = (resolve_policy(spec["policy"], env_kwargs=spec["env_kwargs"]),
                              make_eval_env(spec["env_kwargs"]))
    policy, env = _WORKER_CACHE[key]
    e = evaluate_task(env, policy, spec["task_id"], spec["seed"], spec.get("robot_seed"))
    e["compute_s"] = e["inference_time_s"] + e["reset_time_s"]
    return e


def evaluate_policy(policy, tasks: list, *, env_kwargs: dict | None = None, progress: bool = False,
                    workers: int = 1, ray_address: str | None = None, results_dir=None,
                    resume: bool = False) -> dict:
    """Evaluate ``policy`` on ``tasks`` ``[(task_id, seed), ...]``; returns ``{"summary", "tasks", "wall_time_s"}``.

    A task may be ``(task_id, seed, robot_seed)``: its true robot in an env with ``model_error``.

    ``policy``: a policy object (run here, serially), or its spec for :func:`resolve_policy` (a planner
    name, ``shield:hold``, a saved policy folder), which can also run on ``workers`` processes or a Ray
    cluster (``ray_address``; see :func:`baselines.parallel.fan_out`, also for ``results_dir`` and
    ``resume``). The entries are in the order of ``tasks`` and do not depend on where they ran (except
    the wall-time keys ``inference_time_s``, ``reset_time_s``, ``compute_s`` and their per-step means).
    Without ``env_kwargs`` a saved policy runs in the env settings it was trained with (its ``meta.json``:
    action mode, dt, reward settings), a planner in the default env.
    """
    t0 = time.perf_counter()
    if env_kwargs is None:
        env_kwargs = (policy_env_kwargs(str(policy)) if isinstance(policy, (str, Path))
                      else trained_env_kwargs(getattr(policy, "meta", None)))
    env_kwargs = dict(env_kwargs)
    if isinstance(policy, (str, Path)):
        specs = [{"policy": str(policy), "env_kwargs": env_kwargs, "task_id": t[0], "seed": t[1],
                  **({"robot_seed": t[2]} if len(t) > 2 else {})} for t in tasks]
        entries = fan_out(evaluation_task, specs, workers=workers, ray_address=ray_address, results_dir=results_dir,
                          resume=resume, progress=progress, desc="evaluate")
    else:
        if workers != 1 or ray_address is not None or results_dir is not None:
            raise InvalidInputError("a policy object is evaluated in this process only: pass its folder or planner "
                                    "name to fan the tasks out (workers, ray_address, results_dir)")
        env = make_eval_env(env_kwargs)
        it = tasks
        if progress:
            from tqdm import tqdm

            it = tqdm(tasks, desc="evaluate", unit="task")
        entries = []
        for t in it:
            e = evaluate_task(env, policy, *t)
            e["compute_s"] = e["inference_time_s"] + e["reset_time_s"]
            entries.append(e)
        env.close()
    return {"summary": summarise(entries), "tasks": entries, "wall_time_s": time.perf_counter() - t0}


#: env kwargs of the world a policy was trained in, not of its interface: a suite sets them (``robust``)
WORLD_KWARGS = ("task", *REALISM_KWARGS)


def trained_env_kwargs(meta: dict | None) -> dict:
    """The env kwargs of a policy's ``meta.json`` without :data:`WORLD_KWARGS` (``{}`` for None or a planner).

    So a policy trained on sampled robots (``model_error``) is evaluated on the nominal robot by the nominal
    suites, and on the suite's model error by ``robust``.
    """
    return {k: v for k, v in ((meta or {}).get("env_kwargs") or {}).items() if k not in WORLD_KWARGS}


def policy_env_kwargs(spec) -> dict:
    """The env kwargs a policy was trained with (its ``meta.json``, without ``task``); ``{}`` for a planner.

    ``spec``: a spec string for :func:`resolve_policy` or a policy object with a ``meta`` dict.
    """
    policy = resolve_policy(spec) if isinstance(spec, (str, Path)) else spec
    return trained_env_kwargs(getattr(policy, "meta", None))


def evaluate_suite(spec: str, suite: str, n: int | None = None, *, out=None, workers: int = 1,
                   ray_address: str | None = None, resume: bool = False, progress: bool = True,
                   command: str = "", model_error=None, robots: int = ROBUST_ROBOTS,
                   disturbance: bool = True, force_margin: float | None = None) -> dict:
    """Evaluate the policy ``spec`` on a suite (:func:`suite_tasks`) and write the JSON to ``out`` if given.

    With ``out``, each task's entry is kept in ``<out>.tasks/`` until the JSON is written, so that a run
    stopped part-way continues with ``resume=True``. Returns the JSON's dict: ``summary``, ``tasks`` (in
    suite order), ``wall_time_s``, ``policy``, ``suite``, ``env_kwargs``, ``command``.

    ``robust``: the policy's env plus ``model_error`` (default :data:`ROBUST_MODEL_ERROR`; 0 gives the
    nominal robot's scores) and ``disturbance`` (the paper's study, ``disturbed_*``; 0.3 s per episode, and
    success does not depend on it), on ``robots`` true robots per task. The controller's side (planners,
    the acceleration mode's interval, filters) keeps the nominal model.

    ``force_margin``: run the policy with this acceleration-mode force margin instead of the one it was
    trained with (an ablation: the margin without the training for it); recorded as ``env_overrides``.
    """
    import shutil

    tasks = suite_tasks(suite, n, robots=robots)
    env_kwargs = policy_env_kwargs(spec)
    if suite == "robust":
        env_kwargs.update(model_error=ROBUST_MODEL_ERROR if model_error is None else model_error,
                          disturbance=bool(disturbance))
    elif model_error is not None:
        raise InvalidInputError(f"model_error is an option of the robust suite, not of {suite!r}")
    overrides = {}
    if force_margin is not None:
        if planner_spec(str(spec)) is not None:
            raise InvalidInputError("force_margin: a planner plans at the default margin; use it with a policy")
        overrides["force_margin"] = check_force_margin(force_margin, env_kwargs.get("action_mode", "velocity"))
        env_kwargs.update(overrides)
    results_dir = Path(str(out) + ".tasks") if out is not None else None
    if resume and results_dir is None:
        raise InvalidInputError("--resume needs --out (the per-task results are kept next to it)")
    result = evaluate_policy(spec, tasks, env_kwargs=env_kwargs, progress=progress, workers=workers,
                             ray_address=ray_address, results_dir=results_dir, resume=resume)
    result.update({"policy": spec, "suite": suite, "env_kwargs": env_kwargs, "command": command,
                   **({"env_overrides": overrides} if overrides else {})})
    if out is not None:
        Path(out).write_text(json.dumps(result, indent=2, default=float) + "\n")
        shutil.rmtree(results_dir, ignore_errors=True)
    return result


def policy_task_scores(path, task_id: str, seed: int | None = None, *, disturbance: bool = False,
                       save_plan=None) -> dict:
    """One task's scores of a saved policy, as ``pkm evaluate --planner PATH`` prints them.

    Rolls the policy folder ``path`` out on the task through the env (its ``meta.json`` env kwargs, exact
    scores on the 1 ms record). Returns the SPEC section 6 keys, ``feasible``, ``terminated``,
    ``planning_time_s`` (for a policy: the wall time of all its ``predict`` calls plus ``reset``, the
    compute per task),
    ``inference_time_per_step_s`` and ``steps``. ``save_plan``: write the motion performed
    (``t, zeta, zetadot, zetaddot`` and the task's ``X, Xdot, Xddot`` at the same ``t``) to this .npz.
    A terminated episode (stroke exit or unreachable pose) is infeasible; its scores are those of the
    record up to the end of the path as the env extrapolates it.
    """
    policy = resolve_policy(str(path))          # a policy folder or fallback:FOLDER
    env_kwargs = trained_env_kwargs(policy.meta)
    env_kwargs.update(episode_scores="exact", disturbance=bool(disturbance))
    env = make_eval_env(env_kwargs)
    ep = run_episode(env, policy, task_id, seed)
    task = env.unwrapped.task
    terminated = bool(ep.terminations[-1])
    m = ep.motion
    scores = episode_scores(env, ep, disturbance=disturbance)
    env.close()
    out = {**scores, "terminated": terminated,
           "termination_reason": ep.final_info.get("termination_reason", "") if terminated else "",
           "planning_time_s": ep.inference_time_s + ep.reset_time_s,
           "inference_time_per_step_s": ep.inference_time_s / max(len(ep), 1),
           "steps": len(ep), "planner": str(path), "task_id": task_id, "seed": seed}
    if save_plan is not None:
        X, Xd, Xdd = task.pose(m["t"])
        np.savez(save_plan, **m, X=X, Xdot=Xd, Xddot=Xdd)
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line: evaluate a policy folder or planner name on a suite and write the JSON."""
    parser = argparse.ArgumentParser(prog="python -m training.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="saved policy folder, a planner name (truncated, ikr, ddp, ddp-effort, "
                        "optimal, mpc), "
                        "shield:hold (the lookahead shield alone) or fallback:FOLDER (the folder's policy behind "
                        "the verified fallback)")
    parser.add_argument("--suite", default="heldout", choices=SUITES)
    parser.add_argument("--n", type=int, default=None, help="only the first N random tasks of the suite")
    parser.add_argument("--model-error", type=float, default=None,
                        help=f"robust suite: relative spread of the true robots (default {ROBUST_MODEL_ERROR})")
    parser.add_argument("--robots", type=int, default=ROBUST_ROBOTS,
                        help=f"robust suite: true robots per task (default {ROBUST_ROBOTS})")
    parser.add_argument("--no-disturbance", action="store_true",
                        help="robust suite: skip the paper's disturbance study (success does not depend on it)")
    parser.add_argument("--force-margin", type=float, default=None,
                        help="run the policy (acceleration mode) with this force margin instead of its own, in "
                             "[0, 0.5] (an ablation)")
    parser.add_argument("--out", default=None, help="write the JSON here (default: print the summary)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_fan_out_arguments(parser)
    args = parser.parse_args(argv)
    try:
        import torch

        torch.set_num_threads(args.threads)
    except ImportError:  # pragma: no cover
        pass
    if args.out and Path(args.out).exists() and not args.force:
        parser.error(f"--out {args.out!r} exists; pass --force to replace it")
    command = "python -m training.evaluate " + " ".join(argv if argv is not None else sys.argv[1:])
    try:
        result = evaluate_suite(args.policy, args.suite, args.n, out=args.out, progress=not args.no_progress,
                                command=command, model_error=args.model_error, robots=args.robots,
                                disturbance=not args.no_disturbance, force_margin=args.force_margin,
                                **fan_out_options(args))
    except ValueError as exc:           # InvalidInputError (bad policy, resume mismatch, ...): one line
        print(f"python -m training.evaluate: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result["summary"], indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
