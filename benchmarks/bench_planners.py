"""Planner benchmark (run by hand, never as a test).

    python benchmarks/bench_planners.py                 # findings table + planning times + DDP vs IPOPT
    python benchmarks/bench_planners.py --skip-ipopt    # without casadi
    python benchmarks/bench_planners.py --json out.json
    python benchmarks/bench_planners.py --optimal-only            # only section 4 on the benchmark tasks
    python benchmarks/bench_planners.py --optimal-only --heldout 30   # ... and on held-out seeds 10000-10029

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
   is printed separately).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import pkm_env
import planners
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


def optimal_vs_reference(robot, tasks, ref_starts, ref_intervals):
    """Section 4: one row per task (see the module docstring)."""
    from planners.ipopt_reference import maxmin_reference
    from planners.optimal_bound import path_bound

    rows = []
    first = True
    for task in tasks:
        res = planners.plan("optimal", robot, task)
        build_s = res.diagnostics["nlp_setup_time_s"]
        if first:                       # time a second call: the solver is built once per process
            res = planners.plan("optimal", robot, task)
            first = False
        k_opt, f_opt = _min_kappa(robot, task, res)
        de = planners.plan("ddp-effort", robot, task)
        k_de, f_de = _min_kappa(robot, task, de)
        ref = maxmin_reference(robot, task, starts=ref_starts, n_intervals=ref_intervals)
        b = path_bound(robot, task)
        rows.append(dict(task=task.task_id if task.seed is None else f"random {task.seed}", optimal=k_opt,
                         optimal_feasible=f_opt, optimal_s=res.planning_time_s, optimal_build_s=build_s,
                         optimal_used=res.diagnostics["used"], reference=ref["min_rigidity"],
                         reference_feasible=ref["feasible"], reference_best=ref["best"],
                         reference_setup_s=ref["setup_time_s"], reference_solve_s=ref["solve_time_s"],
                         reference_runs=ref["runs"], bound=b["bound"], bound_error=b["search_error"],
                         ddp_effort=k_de, ddp_effort_feasible=f_de, ddp_effort_s=de.planning_time_s))
        r = rows[-1]
        ratio = r["optimal"] / r["reference"] if r["reference"] else float("nan")
        print(f"| {r['task']} | {r['optimal']:.4f} | {'yes' if f_opt else 'NO'} | {r['optimal_s']:.2f} "
              f"(build {build_s:.1f}) | {r['reference'] if r['reference'] is None else round(r['reference'], 4)} "
              f"({r['reference_best']}) | {'yes' if r['reference_feasible'] else 'NO'} | "
              f"{r['reference_setup_s']:.1f} + {r['reference_solve_s']:.1f} | {100 * ratio:.1f} % | "
              f"{r['bound']:.4f} +- {r['bound_error']:.1e} | {k_de:.4f} {'' if f_de else '(infeasible)'} |",
              flush=True)
    return rows


def print_optimal_header():
    print("\n| task | optimal min kappa_inv | feasible | time [s] | IPOPT reference min kappa_inv (best start) "
          "| feasible | set-up + solve [s] | optimal / reference | path-wise bound +- search error "
          "| ddp-effort min kappa_inv |")
    print("|---|---|---|---|---|---|---|---|---|---|")


def summarise(rows):
    both = [r for r in rows if r["reference_feasible"]]
    ratios = [r["optimal"] / r["reference"] for r in both]
    print(f"\n{len(rows)} tasks: optimal feasible on {sum(r['optimal_feasible'] for r in rows)}, reference on "
          f"{len(both)}; optimal feasible where the reference is: "
          f"{sum(r['optimal_feasible'] for r in both)} / {len(both)}; median optimal / reference "
          f"{100 * statistics.median(ratios):.1f} % (min {100 * min(ratios):.1f} %); median time "
          f"{statistics.median(r['optimal_s'] for r in rows):.2f} s (max {max(r['optimal_s'] for r in rows):.2f} s); "
          f"never above the bound + error: {all(r['optimal'] <= r['bound'] + r['bound_error'] + 1e-9 for r in rows)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-ipopt", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--hard-rho", type=float, default=1.0, help="fraction of each limit in the hard-limit problem")
    ap.add_argument("--optimal-only", action="store_true", help="only section 4 (optimal vs its IPOPT reference)")
    ap.add_argument("--heldout", type=int, default=0, help="section 4 also on this many held-out random tasks")
    ap.add_argument("--ref-starts", default="optimal,ddp-effort,dp,hold",
                    help="comma-separated starts of the IPOPT reference")
    ap.add_argument("--ref-intervals", type=int, default=120, help="intervals of the IPOPT reference's grid")
    args = ap.parse_args()
    robot = pkm_env.Robot()
    starts = tuple(args.ref_starts.split(","))
    if args.optimal_only:
        out = {}
        print_optimal_header()
        out["optimal"] = optimal_vs_reference(robot, [pkm_env.make_task(t, robot=robot) for t in TASKS], starts,
                                              args.ref_intervals)
        if args.heldout:
            held = [pkm_env.make_task("random", seed=s, robot=robot) for s in range(10000, 10000 + args.heldout)]
            out["heldout"] = optimal_vs_reference(robot, held, starts, args.ref_intervals)
            summarise(out["heldout"])
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(out, fh, indent=1, default=float)
        return
    out = {"findings": findings(robot)}
    print_findings(out["findings"])
    out["timings"] = timings(robot, args.repeat)
    if not args.skip_ipopt:
        out["ddp_vs_ipopt"] = ddp_vs_ipopt(robot, args.hard_rho)
        print_optimal_header()
        out["optimal"] = optimal_vs_reference(robot, [pkm_env.make_task(t, robot=robot) for t in TASKS], starts,
                                              args.ref_intervals)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
