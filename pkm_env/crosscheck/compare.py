"""Comparisons of the analytic model with the engines, as tables of rows (used by ``pkm crosscheck``).

The reference motion starts from rest with zero acceleration (``X, zeta = start + amplitude sin^3(w t)``),
so that no engine needs passive velocities set, and is 0.5 s long (physics note, "pitfalls"):
end-effector travel 20 mm, 15 mm and 14 deg, zeta travel 30 mm.

Each row: ``check``, ``preset``, ``quantity``, ``value``, ``tolerance``, ``unit``, ``ok``.
"""

from __future__ import annotations

import time

import numpy as np

from ..control import TrackingController
from ..robot import Robot
from .pymunk_model import PymunkDriver

try:  # the MuJoCo rows (extra "crosscheck")
    from .mujoco_model import mujoco_efforts_check, mujoco_forward_check
except ImportError:
    mujoco_efforts_check = mujoco_forward_check = None

__all__ = ["sin3_motion", "REFERENCE_MOTION", "pymunk_inverse", "pymunk_forward", "analytic_forward", "pymunk_tracking",
           "run_all", "format_table"]


def sin3_motion(X0, dX, z0, dz, w):
    """Motion ``t -> (X, Xdot, Xddot, zeta, zetadot, zetaddot)``, each (..., 3), ``start + amp sin(w t)^3``.

    X0, dX : (3,) [m, m, rad]; z0, dz : (3,) [m]; w : [rad/s].
    """
    X0, dX, z0, dz = (np.asarray(a, dtype=float) for a in (X0, dX, z0, dz))

    def at(t):
        t = np.asarray(t, dtype=float)[..., None]
        s, c = np.sin(w * t), np.cos(w * t)
        f, fd, fdd = s**3, 3 * s**2 * c * w, w**2 * (6 * s * c**2 - 3 * s**3)
        return X0 + f * dX, fd * dX, fdd * dX, z0 + f * dz, fd * dz, fdd * dz

    return at


#: the cross-check motion: 1 Hz, rest-to-motion, well away from singularities (kappa_inv > 0.5)
REFERENCE_MOTION = sin3_motion([0.01, -0.01, 0.1], [0.02, 0.015, 0.25], [0.02, -0.03, 0.05],
                               [0.03, 0.02, -0.02], 2 * np.pi)


def _samples(robot, duration, dt, motion):
    t = dt * np.arange(int(round(duration / dt)) + 1)
    m = motion(t)
    q, qd, _ = robot.full_coordinates(*m)
    return t, q, qd, robot.inverse_dynamics(*m)


def pymunk_inverse(robot, *, dt=1e-4, iterations=20, duration=0.5, motion=REFERENCE_MOTION) -> dict:
    """Efforts pymunk needs along the motion vs the analytic inverse dynamics.

    Returns ``rel_error`` (6,): per actuator ``max_t |u_pymunk - u| / max_t |u|``, ``peak`` (6,) [N m, N],
    ``loop_residual_m``, ``wall_s`` and ``steps``.
    """
    t, q, qd, u = _samples(robot, duration, dt, motion)
    peak = np.abs(u[1:]).max(axis=0)
    bias = 2.0 * peak + 0.1 * robot.params.effort_limit_array
    drv = PymunkDriver(robot, dt=dt, iterations=iterations, bias_effort=bias)
    drv.reset(q[0], qd[0])
    t0 = time.perf_counter()
    e, _ = drv.drive(q[1:])
    wall = time.perf_counter() - t0
    return {"rel_error": np.abs(e - u[1:]).max(axis=0) / peak, "peak": peak, "loop_residual_m": drv.loop_residual(),
            "wall_s": wall, "steps": len(t) - 1}


def pymunk_forward(robot, *, dt=1e-4, iterations=20, duration=0.5, motion=REFERENCE_MOTION) -> dict:
    """Forward dynamics in pymunk under the analytic inverse-dynamics efforts vs the planned motion.

    Returns ``position_error_um``, ``angle_error_urad`` (max over time), ``travel`` (3,) [m, m, rad],
    ``loop_residual_m``, ``wall_s``, ``steps``.
    """
    t, q, qd, u = _samples(robot, duration, dt, motion)
    drv = PymunkDriver(robot, dt=dt, iterations=iterations)
    drv.reset(q[0], qd[0])
    t0 = time.perf_counter()
    X = drv.simulate(u[1:])                      # the effort of step k belongs to t_{k+1}
    wall = time.perf_counter() - t0
    d = X - q[1:, 9:]
    return {"position_error_um": 1e6 * float(np.hypot(d[:, 0], d[:, 1]).max()),
            "angle_error_urad": 1e6 * float(np.abs(d[:, 2]).max()), "travel": np.ptp(q[:, 9:], axis=0),
            "loop_residual_m": drv.loop_residual(), "wall_s": wall, "steps": len(t) - 1}


def analytic_forward(robot, *, duration=0.5, output_dt=1e-3, motion=REFERENCE_MOTION) -> dict:
    """The project's forward dynamics under the same efforts (exact at every RK4 stage), vs the motion."""
    t = np.arange(int(round(duration / output_dt)) + 1) * output_dt
    m0 = motion(0.0)
    q0, qd0 = robot.consistent_state(m0[0], m0[3], m0[1], m0[4])
    # RK4 stages fall on a grid of output_dt / 2: tabulate the exact efforts there (one batched call)
    half = 0.5 * output_dt
    table = robot.inverse_dynamics(*motion(half * np.arange(2 * len(t) - 1)))

    def efforts(tt, qq, qqd):
        return table[int(round(tt / half))]

    t0 = time.perf_counter()
    tr = robot.forward_dynamics(t, q0, qd0, efforts, max_step=output_dt)
    wall = time.perf_counter() - t0
    X = motion(t)[0]
    d = tr.X - X
    return {"position_error_um": 1e6 * float(np.hypot(d[:, 0], d[:, 1]).max()),
            "angle_error_urad": 1e6 * float(np.abs(d[:, 2]).max()), "residual_m": float(tr.residual.max()),
            "wall_s": wall}


def pymunk_tracking(robot, t, X, Xdot, Xddot, zeta, zetadot, zetaddot, *, moment=None, dt=1e-4,
                    iterations=20) -> dict:
    """The disturbance study of :func:`pkm_env.disturbance.simulate_disturbed`, in pymunk.

    The same saturated tracking controller (reference and feed-forward from the plan) acts on the
    engine's state every step (a one-step delay, O(dt)); the moment is applied to the end-effector.
    Returns ``t`` (K,), ``X`` (K, 3) at the plan's samples, ``final_error_mm``, ``final_error_deg``,
    ``max_error_mm``, ``max_error_deg``, ``wall_s``, ``steps``.
    """
    moment = robot.params.disturbance_moment if moment is None else float(moment)
    t = np.asarray(t, dtype=float)
    ctrl = TrackingController.from_plan(robot.params, t, X, Xdot, Xddot, zeta, zetadot, zetaddot)
    q0, qd0 = robot.consistent_state(X[0], zeta[0], Xdot[0], zetadot[0])
    drv = PymunkDriver(robot, dt=dt, iterations=iterations)
    drv.reset(q0, qd0)
    n = int(round((t[-1] - t[0]) / dt))
    every = max(1, int(round((t[1] - t[0]) / dt)))
    Xs = [np.array(q0[9:])]
    t0 = time.perf_counter()
    for k in range(n):
        q, qd = drv.state()
        drv.step(ctrl(t[0] + (k + 1) * dt, q, qd), moment)
        if (k + 1) % every == 0:
            Xs.append(np.array([*drv.platform.position, drv.platform.angle]))
    wall = time.perf_counter() - t0
    Xs = np.array(Xs)
    X_plan = np.asarray(X)[: len(Xs)]
    d = Xs - X_plan
    e_mm, e_deg = 1000 * np.hypot(d[:, 0], d[:, 1]), np.rad2deg(np.abs(d[:, 2]))
    return {"t": t[: len(Xs)], "X": Xs, "final_error_mm": float(e_mm[-1]), "final_error_deg": float(e_deg[-1]),
            "max_error_mm": float(e_mm.max()), "max_error_deg": float(e_deg.max()), "wall_s": wall, "steps": n}


def _row(check, preset, quantity, value, tol, unit):
    return {"check": check, "preset": preset, "quantity": quantity, "value": float(value),
            "tolerance": float(tol), "unit": unit, "ok": bool(value <= tol)}


def run_all(presets=("prototype", "links_only"), *, mujoco: bool = True) -> list[dict]:
    """Every comparison for each preset; MuJoCo rows only when ``mujoco`` is importable."""
    rows = []
    names = ["tau1", "tau2", "tau3", "F1", "F2", "F3"]
    for preset in presets:
        robot = Robot(preset)
        inv = pymunk_inverse(robot)
        for k, name in enumerate(names):
            rows.append(_row("pymunk inverse dynamics (dt 1e-4)", preset, f"{name} error / peak",
                             inv["rel_error"][k], 5e-4, "-"))
        fwd = pymunk_forward(robot)
        rows.append(_row("pymunk forward dynamics 0.5 s", preset, "end-effector position error",
                         fwd["position_error_um"], 2.0, "um"))
        rows.append(_row("pymunk forward dynamics 0.5 s", preset, "end-effector angle error",
                         fwd["angle_error_urad"], 50.0, "urad"))
        ana = analytic_forward(robot)
        rows.append(_row("analytic forward dynamics 0.5 s", preset, "end-effector position error",
                         ana["position_error_um"], 1.0, "um"))
        rows.append(_row("analytic forward dynamics 0.5 s", preset, "loop residual |g|", ana["residual_m"], 1e-9, "m"))
        if mujoco:
            if mujoco_efforts_check is None:
                continue
            res = mujoco_efforts_check(robot, n_states=50, seed=0)
            rows.append(_row("mujoco exact efforts, 50 states", preset, "max relative error",
                             res["max_rel_error"], 1e-9, "-"))
            res = mujoco_forward_check(robot, REFERENCE_MOTION)
            rows.append(_row("mujoco RK4 forward 0.5 s (dt 1e-4)", preset, "end-effector position error",
                             res["position_error_um"], 0.05, "um"))
            rows.append(_row("mujoco RK4 forward 0.5 s (dt 1e-4)", preset, "end-effector angle error",
                             res["angle_error_urad"], 0.5, "urad"))
    return rows


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of ``rows``."""
    head = f"{'check':36s} {'preset':11s} {'quantity':30s} {'value':>11s} {'tolerance':>10s} unit  ok"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['check']:36s} {r['preset']:11s} {r['quantity']:30s} {r['value']:11.3e} "
                     f"{r['tolerance']:10.1e} {r['unit']:5s} {'yes' if r['ok'] else 'NO'}")
    return "\n".join(lines)
