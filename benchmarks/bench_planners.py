"""Planner benchmark (run by hand, never as a test).

    python benchmarks/bench_planners.py                 # findings table + planning times + DDP vs IPOPT
    python benchmarks/bench_planners.py --skip-ipopt    # without casadi
    python benchmarks/bench_planners.py --json out.json
    python benchmarks/bench_planners.py --optimal-only            # only section 4 on the benchmark tasks
    python benchmarks/bench_planners.py --optimal-only --heldout 30   # ... and on held-out seeds 10000-10029
    # the slow reference once, in the background, resumable; then optimal's figures (on a quiet machine)
    nice -n 19 python benchmarks/bench_planners.py --optimal-only --heldout 30 --part reference --json runs/h.json
    python benchmarks/bench_planners.py --optimal-only --heldout 30 --part optimal --json runs/h.json

1. The findings table of docs/planners.md: every planner on both benchmark tasks with the default robot,
   scored by ``pkm_env.scores.score_motion`` (disturbance included).
2. Planning wall time per planner and task (median of ``--repeat`` runs).
3. DDP against CasADi + IPOPT on the same discretised problems, in one run: the paper's problem (tracking +
   accelerations, LQ), the penalised problem of ``ddp-effort`` at its final weights (same cost), and the
   hard-limit problem (IPOPT only: limits as constraints). Cost gap, worst limit violation at the nodes,
   iterations and wall times (IPOPT's set-up separately).
4. ``optimal`` against its IPOPT reference (``planners.ipopt_reference.maxmin_reference``: the same max-min
   problem on a 3x finer grid, limits at their full values, several starts) and the path-wise bound
   (``planners.optimal_bound.path_bound``): min kappa_inv, feasibility and time per task, ``ddp-effort``
   beside them; with ``--heldout N`` also on the random tasks of seeds 10000 .. 10000 + N - 1 (medians
   printed). ``optimal``'s time is that of a call after the solver was built (the build, once per process,
   is left out), wall and CPU. Each reference start has a CPU-time limit (``--ref-time-limit``; where
   it ran out is recorded and counted), and the reference's plan is checked again at 1 ms by
   ``planners.ipopt_reference.independent_check`` (energy-based efforts). With ``--json`` the rows are
   written after every task and an existing file is continued: ``--part reference`` fills in the tasks
   without a reference, ``--part optimal`` recomputes ``optimal``'s columns only.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

import pkm_env
import planners
from pkm_env.fileio import atomic_write
from pkm_env.scores import score_motion
from planners._common import efforts_along

TASKS = ["rotate-singular", "line-singular"]
NAMES = ["truncated", "ikr", "ddp", "ddp-effort", "optimal"]


def findings(robot):
    rows = []
    for tid in TASKS:
        task = pkm_env.make_task(tid, robot=robot)
        for name in NAMES:
            res = planners.plan(name, robot, task)
            s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=True)
            d = s.as_dict()
            rows.append(dict(task=tid, planner=name, max_zeta_force_N=float(np.max(np.abs(s.efforts[:, 3:]))),
                             max_theta_torque_Nm=float(np.max(np.abs(s.efforts[:, :3]))),
                             max_zeta_speed=float(np.max(np.abs(res.zetadot))), **d,
                             planning_time_s=res.planning_time_s))
    return rows


def print_findings(rows):
    print("| task | planner | peak effort ratio | max zeta force [N] | max zeta speed [m/s] | min / mean kappa_inv "
          "| crossing | stroke | speed | feasible | disturbed final / max error [mm; deg] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['task']} | {r['planner']} | {r['peak_effort_ratio']:.3g} | {r['max_zeta_force_N']:.0f} | "
              f"{r['max_zeta_speed']:.3f} | {r['min_rigidity']:.3f} / {r['mean_rigidity']:.3f} | "
              f"{'yes' if r['singularity_crossing'] else 'no'} | {'ok' if r['stroke_ok'] else 'VIOLATED'} | "
              f"{'ok' if r['speed_ok'] else 'VIOLATED'} | {'yes' if r['feasible'] else 'no'} | "
              f"{r['disturbed_final_error_mm']:.3g} / {r['disturbed_max_error_mm']:.3g}; "
              f"{r['disturbed_final_error_deg']:.3g} / {r['disturbed_max_error_deg']:.3g} |")


def timings(robot, repeat):
    rows = []
    for tid in TASKS:
        task = pkm_env.make_task(tid, robot=robot)
        for name in NAMES:
            ts = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                res = planners.plan(name, robot, task)
                ts.append(time.perf_counter() - t0)
            rows.append(dict(task=tid, planner=name, median_s=statistics.median(ts), min_s=min(ts), nit=res.nit))
    print("\n| task | planner | planning time median [s] | min [s] | iterations |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['task']} | {r['planner']} | {r['median_s']:.2f} | {r['min_s']:.2f} | {r['nit']} |")
    return rows


def _violation(robot, task, model, xs, us):
    """Worst excess over 1 of |ratio| to the limits at the nodes: effort, zeta speed, stroke."""
    p = robot.params
    eff = efforts_along(robot, task, model.t[:-1], xs[:-1, :3], xs[:-1, 3:], us) / p.effort_limit_array
    return dict(effort=float(max(np.max(np.abs(eff)) - 1, 0)),
                speed=float(max(np.max(np.abs(xs[:, 3:])) / p.zeta_speed_limit - 1, 0)),
                stroke=float(max(np.max(np.abs(xs[:, :3])) / p.zeta_max - 1, 0)))


def ddp_vs_ipopt(robot, hard_rho=1.0):
    from planners.ddp import StageModel, rollout, solve
    from planners.global_opt import _setup, plan_ddp
    from planners.ipopt_reference import solve_ipopt

    rows = []
    for tid in TASKS:
        task = pkm_env.make_task(tid, robot=robot)
        base = plan_ddp(robot, task, keep_stroke=False)
        it = base["_internals"]
        m0, x0 = it["model"], it["x0"]
        _, _, _, _, _, u_ikr, _ = _setup(robot, task, it["reference"], 5, None)
        # (a) the paper's problem: tracking + accelerations (an LQ problem)
        t0 = time.perf_counter()
        d = solve(m0, x0, u_ikr)
        t_ddp = time.perf_counter() - t0
        ip = solve_ipopt(m0, x0, us0=u_ikr)
        rows.append(dict(task=tid, problem="tracking + acceleration (ddp)", ddp_cost=d.cost, ipopt_cost=ip["cost"],
                         ddp_nit=d.nit, ipopt_nit=ip["iterations"], ddp_s=t_ddp, ipopt_setup_s=ip["setup_time_s"],
                         ipopt_solve_s=ip["solve_time_s"], ddp_violation=_violation(robot, task, m0, d.xs, d.us),
                         ipopt_violation=_violation(robot, task, m0, ip["xs"], ip["us"]), status=ip["status"]))
        # (b) the penalised problem of ddp-effort at its final weights
        eff = planners.plan("ddp-effort", robot, task)
        w = eff.diagnostics["final_weights"]
        model = StageModel(m0.dt, m0.reference, robot=robot, task=task, w_effort=w["effort"], w_speed=w["speed"],
                           w_stroke=w["stroke"], rho=eff.settings["rho"])
        t0 = time.perf_counter()
        d = solve(model, x0, u_ikr)
        t_ddp = time.perf_counter() - t0
        ip = solve_ipopt(model, x0, us0=u_ikr)
        rows.append(dict(task=tid, problem="+ effort/speed/stroke penalties (ddp-effort)", ddp_cost=d.cost,
                         ipopt_cost=ip["cost"], ddp_nit=d.nit, ipopt_nit=ip["iterations"], ddp_s=t_ddp,
                         ipopt_setup_s=ip["setup_time_s"], ipopt_solve_s=ip["solve_time_s"],
                         ddp_violation=_violation(robot, task, model, d.xs, d.us),
                         ipopt_violation=_violation(robot, task, model, ip["xs"], ip["us"]), status=ip["status"]))
        # (c) the hard-limit problem (IPOPT only: limits at 1 as constraints), from the ddp-effort plan's
        # controls; the DDP column is the tracking + acceleration cost of that plan (penalties excluded)
        hard = StageModel(m0.dt, m0.reference, robot=robot, task=task, rho=hard_rho)
        u_eff = _node_controls(eff, m0)
        x_eff = rollout(m0, x0, u_eff)
        ih = solve_ipopt(hard, x0, us0=u_eff, hard_limits=True)
        rows.append(dict(task=tid, problem=f"hard limits at {hard_rho:g} (IPOPT) vs the ddp-effort plan",
                         ddp_cost=_plain_cost(model, x_eff, u_eff),
                         ipopt_cost=ih["cost"], ddp_nit=d.nit, ipopt_nit=ih["iterations"], ddp_s=t_ddp,
                         ipopt_setup_s=ih["setup_time_s"], ipopt_solve_s=ih["solve_time_s"],
                         ddp_violation=_violation(robot, task, model, x_eff, u_eff),
                         ipopt_violation=_violation(robot, task, model, ih["xs"], ih["us"]), status=ih["status"]))
    print("\n| task | problem | DDP cost | IPOPT cost | rel. gap | DDP iters / time [s] "
          "| IPOPT iters / set-up + solve [s] "
          "| worst violation DDP / IPOPT (effort, speed, stroke; ratio - 1) | IPOPT status |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        gap = (r["ddp_cost"] - r["ipopt_cost"]) / abs(r["ipopt_cost"])
        dv, iv = r["ddp_violation"], r["ipopt_violation"]
        print(f"| {r['task']} | {r['problem']} | {r['ddp_cost']:.10g} | {r['ipopt_cost']:.10g} | {gap:.1e} | "
              f"{r['ddp_nit']} / {r['ddp_s']:.3f} | {r['ipopt_nit']} / {r['ipopt_setup_s']:.2f} + "
              f"{r['ipopt_solve_s']:.2f} | ({dv['effort']:.1e}, {dv['speed']:.1e}, {dv['stroke']:.1e}) / "
              f"({iv['effort']:.1e}, {iv['speed']:.1e}, {iv['stroke']:.1e}) | {r['status']} |")
    return rows


def _node_controls(plan, model):
    """The plan's constant accelerations on the DDP intervals (the plan holds them over each)."""
    counts = np.rint(model.dt / (plan.t[1] - plan.t[0])).astype(int)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return np.asarray(plan.zetaddot)[starts]


def _plain_cost(model, xs, us):
    """The model's cost without its penalty terms (the objective of the hard-limit problem)."""
    from planners.ddp import StageModel

    plain = StageModel(model.dt, model.reference, w_track=model.w_track, w_acc=model.w_acc,
                       w_terminal=model.w_terminal, w_terminal_speed=model.w_terminal_speed)
    return plain.calc(plain.create_data(), xs, us)


def _min_kappa(robot, task, res):
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    return float(s.min_rigidity), bool(s.feasible)


def _task_key(task):
    return task.task_id if task.seed is None else f"random {task.seed}"


def reference_row(robot, task, ref_starts, ref_intervals, ref_time_limit):
    """The slow half of a section-4 row: the IPOPT reference, the path-wise bound and ``ddp-effort``."""
    from planners.ipopt_reference import maxmin_reference
    from planners.optimal_bound import path_bound

    de = planners.plan("ddp-effort", robot, task)
    k_de, f_de = _min_kappa(robot, task, de)
    ref = maxmin_reference(robot, task, starts=ref_starts, n_intervals=ref_intervals, time_limit_s=ref_time_limit)
    b = path_bound(robot, task)
    return dict(reference=ref["min_rigidity"], reference_feasible=ref["feasible"], reference_best=ref["best"],
                reference_setup_s=ref["setup_time_s"], reference_solve_s=ref["solve_time_s"],
                reference_runs=ref["runs"], reference_check=ref["check"], reference_intervals=ref["n_intervals"],
                reference_time_limit_s=ref["time_limit_s"], reference_starts=ref["starts"],
                bound=b["bound"], bound_error=b["search_error"],
                ddp_effort=k_de, ddp_effort_feasible=f_de, ddp_effort_s=de.planning_time_s)


def optimal_row(robot, task, repeat=1):
    """The fast half: ``optimal``'s min kappa_inv, feasibility and planning time (median of ``repeat`` calls
    after the solver was built; wall and CPU time)."""
    walls, cpus = [], []
    for _ in range(max(1, int(repeat))):
        c0 = time.process_time()
        res = planners.plan("optimal", robot, task)
        cpus.append(time.process_time() - c0)
        walls.append(res.planning_time_s)
    k_opt, f_opt = _min_kappa(robot, task, res)
    return dict(optimal=k_opt, optimal_feasible=f_opt, optimal_s=statistics.median(walls),
                optimal_cpu_s=statistics.median(cpus), optimal_used=res.diagnostics["used"],
                optimal_nit=int(res.nit), optimal_build_s=res.diagnostics["nlp_setup_time_first_build_s"])


def _save(path, data):
    if path:
        atomic_write(path, lambda fh: json.dump(data, fh, indent=1, default=float))


def optimal_vs_reference(robot, tasks, ref_starts, ref_intervals, *, ref_time_limit=120.0, part="both",
                         json_path=None, data=None, repeat=1):
    """Section 4 on ``tasks`` (see the module docstring); returns the rows.

    ``part``: ``"reference"`` (the reference, bound and ``ddp-effort`` of every task that has none in
    ``data`` yet), ``"optimal"`` (``optimal``'s figures, always recomputed) or ``"both"``. ``data``
    (``{"tasks": {key: row}}``, loaded from ``json_path``) is updated and written after every task, so an
    interrupted run continues where it stopped.
    """
    data = {"tasks": {}} if data is None else data
    rows = data.setdefault("tasks", {})
    if part in ("optimal", "both") and tasks:       # build the solver outside the timed calls
        t0 = time.perf_counter()
        planners.plan("optimal", robot, tasks[0])
        data["optimal_first_call_s"] = time.perf_counter() - t0
    out = []
    for task in tasks:
        key = _task_key(task)
        row = rows.setdefault(key, {"task": key})
        if part in ("reference", "both") and "reference" not in row:
            row.update(reference_row(robot, task, ref_starts, ref_intervals, ref_time_limit))
            _save(json_path, data)
        if part in ("optimal", "both"):
            row.update(optimal_row(robot, task, repeat))
            _save(json_path, data)
        print_optimal_row(row)
        out.append(row)
    return out


def print_optimal_row(r):
    def f(v, fmt=".4f"):
        return "-" if v is None else format(v, fmt)

    has_ref, has_opt = "reference" in r, "optimal" in r
    ratio = r["optimal"] / r["reference"] if has_ref and has_opt and r["reference"] else None
    timed = sum(x.get("timed_out", False) for x in r.get("reference_runs", []))
    chk = r.get("reference_check") or {}
    print(f"| {r['task']} | {f(r.get('optimal'))} | {('yes' if r['optimal_feasible'] else 'NO') if has_opt else '-'} "
          f"| {f(r.get('optimal_s'), '.2f')} / {f(r.get('optimal_cpu_s'), '.2f')} "
          f"| {f(r.get('reference'))} ({r.get('reference_best')}) "
          f"| {('yes' if r['reference_feasible'] else 'NO') if has_ref else '-'} "
          f"| {f(chk.get('peak_effort_ratio'), '.4f')} "
          f"| {f(r.get('reference_setup_s'), '.1f')} + {f(r.get('reference_solve_s'), '.1f')}"
          f"{f' ({timed} capped)' if timed else ''} | {'-' if ratio is None else f'{100 * ratio:.1f} %'} "
          f"| {f(r.get('bound'))} +- {f(r.get('bound_error'), '.1e')} | {f(r.get('ddp_effort'))}"
          f"{'' if r.get('ddp_effort_feasible', True) else ' (infeasible)'} |", flush=True)


def print_optimal_header():
    print("\n| task | optimal min kappa_inv | feasible | time wall / CPU [s] | IPOPT reference min kappa_inv "
          "(best start) | feasible | reference peak effort ratio, energy-based check | set-up + solve [s] "
          "| optimal / reference | path-wise bound +- search error | ddp-effort min kappa_inv |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")


def summarise(rows):
    rows = [r for r in rows if "optimal" in r and "reference" in r]
    if not rows:
        return
    both = [r for r in rows if r["reference_feasible"]]
    ratios = [r["optimal"] / r["reference"] for r in both]
    print(f"\n{len(rows)} tasks: optimal feasible on {sum(r['optimal_feasible'] for r in rows)}, reference on "
          f"{len(both)}; optimal feasible where the reference is: "
          f"{sum(r['optimal_feasible'] for r in both)} / {len(both)}; median optimal / reference "
          f"{100 * statistics.median(ratios):.1f} % (min {100 * min(ratios):.1f} %); median time "
          f"{statistics.median(r['optimal_s'] for r in rows):.2f} s wall, "
          f"{statistics.median(r['optimal_cpu_s'] for r in rows):.2f} s CPU "
          f"(max {max(r['optimal_s'] for r in rows):.2f} s wall); "
          f"never above the bound + error: {all(r['optimal'] <= r['bound'] + r['bound_error'] + 1e-9 for r in rows)}; "
          f"reference starts capped on {sum(any(x.get('timed_out') for x in r['reference_runs']) for r in rows)} tasks")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-ipopt", action="store_true")
    ap.add_argument("--json", default=None, help="write the results here (section 4: read first and continued)")
    ap.add_argument("--hard-rho", type=float, default=1.0, help="fraction of each limit in the hard-limit problem")
    ap.add_argument("--optimal-only", action="store_true", help="only section 4 (optimal vs its IPOPT reference)")
    ap.add_argument("--heldout", type=int, default=0, help="section 4 also on this many held-out random tasks")
    ap.add_argument("--heldout-only", action="store_true", help="section 4 without the two benchmark tasks")
    ap.add_argument("--part", choices=("both", "reference", "optimal"), default="both",
                    help="section 4: the reference (kept once in --json), optimal (always redone) or both")
    ap.add_argument("--optimal-repeat", type=int, default=1, help="section 4: optimal's time = median of this many")
    ap.add_argument("--ref-starts", default="optimal,ddp-effort,dp,hold",
                    help="comma-separated starts of the IPOPT reference")
    ap.add_argument("--ref-intervals", type=int, default=120, help="intervals of the IPOPT reference's grid")
    ap.add_argument("--ref-time-limit", type=float, default=120.0,
                    help="[s] CPU-time limit of each reference start's solve (0: none)")
    args = ap.parse_args()
    robot = pkm_env.Robot()
    starts = tuple(args.ref_starts.split(","))
    cap = args.ref_time_limit if args.ref_time_limit > 0 else None
    if args.optimal_only:
        data = {"tasks": {}}
        if args.json and os.path.exists(args.json):
            with open(args.json) as fh:
                data = json.load(fh)
        tasks = [] if args.heldout_only else [pkm_env.make_task(t, robot=robot) for t in TASKS]
        tasks += [pkm_env.make_task("random", seed=s, robot=robot) for s in range(10000, 10000 + args.heldout)]
        print_optimal_header()
        rows = optimal_vs_reference(robot, tasks, starts, args.ref_intervals, ref_time_limit=cap, part=args.part,
                                    json_path=args.json, data=data, repeat=args.optimal_repeat)
        held = [r for r in rows if r["task"].startswith("random")]
        summarise(held)
        return
    out = {"findings": findings(robot)}
    print_findings(out["findings"])
    out["timings"] = timings(robot, args.repeat)
    if not args.skip_ipopt:
        out["ddp_vs_ipopt"] = ddp_vs_ipopt(robot, args.hard_rho)
        print_optimal_header()
        out["optimal"] = optimal_vs_reference(robot, [pkm_env.make_task(t, robot=robot) for t in TASKS], starts,
                                              args.ref_intervals, ref_time_limit=cap)
    if args.json:
        _save(args.json, out)


if __name__ == "__main__":
    main()
