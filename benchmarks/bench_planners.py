"""Planner benchmark (run by hand, never as a test).

    python benchmarks/bench_planners.py                 # findings table + planning times + DDP vs IPOPT
    python benchmarks/bench_planners.py --skip-ipopt    # without casadi
    python benchmarks/bench_planners.py --json out.json

1. The findings table of docs/planners.md: every planner on both benchmark tasks with the default robot,
   scored by ``pkm_env.scores.score_motion`` (disturbance included).
2. Planning wall time per planner and task (median of ``--repeat`` runs).
3. DDP against CasADi + IPOPT on the same discretised problems, in one run: the paper's problem (tracking +
   accelerations, LQ), the penalised problem of ``ddp-effort`` at its final weights (same cost), and the
   hard-limit problem (IPOPT only: limits as constraints). Cost gap, worst limit violation at the nodes,
   iterations and wall times (IPOPT's set-up separately).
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
NAMES = ["truncated", "ikr", "ddp", "ddp-effort"]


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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-ipopt", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--hard-rho", type=float, default=1.0, help="fraction of each limit in the hard-limit problem")
    args = ap.parse_args()
    robot = pkm_env.Robot()
    out = {"findings": findings(robot)}
    print_findings(out["findings"])
    out["timings"] = timings(robot, args.repeat)
    if not args.skip_ipopt:
        out["ddp_vs_ipopt"] = ddp_vs_ipopt(robot, args.hard_rho)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
