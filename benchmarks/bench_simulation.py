"""Simulated seconds per wall second: the analytic forward dynamics against pymunk, same task, same controller.

Run by hand: ``python benchmarks/bench_simulation.py [--task rotate-singular] [--planner ikr] [--repeat 3]``
(pin one core with ``taskset -c 0`` to measure "one core"). The plan is the named planner's zeta(t) along
the task (``--planner none``: constant ``task.start_zeta``). Both engines run the saturated tracking
controller and the paper's -0.3 N m disturbance:

- analytic, as the disturbance study runs it: RK4 with projection at 2 ms (``simulate_disturbed``);
- analytic through the general API at 1 ms steps (``Robot.forward_dynamics`` with the controller);
- pymunk at dt = 1e-4 s, 20 iterations: the step its cross-check tolerances need (first order in dt).

Prints each rate, the disturbed errors each engine finds, and the ratio analytic / pymunk.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import pkm_env
from pkm_env.control import TrackingController
from pkm_env.crosscheck.compare import pymunk_tracking
from pkm_env.disturbance import simulate_disturbed
from pkm_env.tasks import make_task


def get_plan(robot, task, planner):
    t = task.sample_times()
    X, Xd, Xdd = task.pose(t)
    if planner == "none":
        z = np.broadcast_to(task.start_zeta, (t.size, 3))
        return t, X, Xd, Xdd, z, np.zeros_like(z), np.zeros_like(z)
    from planners import plan

    res = plan(planner, robot, task)
    return res.t, X, Xd, Xdd, res.zeta, res.zetadot, res.zetaddot


def best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="rotate-singular")
    ap.add_argument("--planner", default="ikr", help="planner name, or 'none' for constant start_zeta")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = pkm_env.Robot()
    task = make_task(args.task)
    plan = get_plan(robot, task, args.planner)
    T = float(plan[0][-1] - plan[0][0])
    print(f"task {args.task} ({T:.2f} s), planner {args.planner}, moment {robot.params.disturbance_moment} N m")

    w_study, res = best_of(lambda: simulate_disturbed(robot, *plan), args.repeat)
    d = res.as_dict()
    print(f"analytic, disturbance study (RK4 2 ms):  {T / w_study:8.2f} simulated s / wall s  ({w_study:.3f} s)  "
          f"completed={res.completed}  final {d['disturbed_final_error_mm']:.4f} mm "
          f"{d['disturbed_final_error_deg']:.4f} deg, max {d['disturbed_max_error_mm']:.4f} mm "
          f"{d['disturbed_max_error_deg']:.4f} deg")

    ctrl = TrackingController.from_plan(robot.params, *plan)
    q0, qd0 = robot.consistent_state(plan[1][0], plan[4][0], plan[2][0], plan[5][0])
    wrench = np.array([0.0, 0.0, robot.params.disturbance_moment])
    w_api, tr = best_of(lambda: robot.forward_dynamics(plan[0], q0, qd0, ctrl, wrench, max_step=1e-3), args.repeat)
    print(f"analytic, forward_dynamics (RK4 1 ms):   {T / w_api:8.2f} simulated s / wall s  ({w_api:.3f} s)  "
          f"max |g| {tr.residual.max():.1e} m")

    w_pm, pm = best_of(lambda: pymunk_tracking(robot, *plan, dt=1e-4, iterations=20), 1)
    w_pm = pm["wall_s"]
    print(f"pymunk (dt 1e-4, 20 iterations):         {T / w_pm:8.2f} simulated s / wall s  ({w_pm:.3f} s)  "
          f"final {pm['final_error_mm']:.4f} mm {pm['final_error_deg']:.4f} deg, max {pm['max_error_mm']:.4f} mm "
          f"{pm['max_error_deg']:.4f} deg")
    print(f"ratio analytic / pymunk: {w_pm / w_study:.1f}x (disturbance study), {w_pm / w_api:.1f}x (1 ms API)")


if __name__ == "__main__":
    main()
