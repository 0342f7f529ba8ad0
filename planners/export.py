"""Export a plan for the prototype's EPOS2 boards in Interpolated Position Mode (paper section 2).

In that mode each board receives points of (position, velocity, time step) and interpolates them with
splines. :func:`epos2_points` turns a plan into those points for the six actuators at a chosen period,
:func:`write_epos2_csv` writes them as CSV: one row per point, for each actuator (Theta order) its
position, velocity and time step (the time from this point to the next; the last row's is 0, the end
of the trajectory).

Units: SI joint units by default (``rad``, ``rad/s`` for theta; ``m``, ``m/s`` for zeta); with
``motor_units=True`` the EPOS2 units: position in quadcounts of the motor encoder and velocity in motor
rpm, through the gearhead ratio (3.5:1) and, for zeta, the screw pitch (10 mm per turn). The encoder
resolution is not published (``counts_per_turn``: set it to the encoder's counts per turn times 4).
"""

from __future__ import annotations

import csv

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.kinematics import actuator_positions

__all__ = ["epos2_points", "write_epos2_csv", "ACTUATOR_NAMES"]

ACTUATOR_NAMES = ("theta1", "theta2", "theta3", "zeta1", "zeta2", "zeta3")
#: EPOS2 IPM time steps are whole milliseconds in 1..255
_MAX_PERIOD_MS = 255


def epos2_points(robot, task, plan, *, period_ms: int = 10, motor_units: bool = False, gear_ratio: float = 3.5,
                 screw_pitch_m: float = 0.010, counts_per_turn: int = 2048):
    """Points (position, velocity, time step) per actuator of ``plan`` every ``period_ms`` milliseconds.

    Parameters
    ----------
    robot : Robot
    task : Task
    plan : PlanResult
        Sampled at 1 ms (``plan.t``).
    period_ms : int
        Time step between points [ms], 1 to 255 (EPOS2 IPM); a multiple of the plan's sampling.
    motor_units : bool
        Positions in quadcounts and velocities in motor rpm instead of SI joint units.
    gear_ratio, screw_pitch_m, counts_per_turn :
        Drive train for ``motor_units``: gearhead ratio, screw pitch [m/turn], encoder quadcounts per turn.

    Returns
    -------
    dict with ``t`` (K,) [s], ``position`` (K, 6), ``velocity`` (K, 6), ``time_step_ms`` (K,) int, ``units``.

    """
    if isinstance(period_ms, bool) or not isinstance(period_ms, (int, np.integer)) or not (
            1 <= period_ms <= _MAX_PERIOD_MS):
        raise InvalidInputError(f"period_ms must be an integer from 1 to {_MAX_PERIOD_MS} ms, got {period_ms!r}")
    t = np.asarray(plan.t, dtype=float)
    h = float(np.mean(np.diff(t)))
    stride = int(round(period_ms * 1e-3 / h))
    if stride < 1 or abs(stride * h - period_ms * 1e-3) > 1e-9:
        raise InvalidInputError(f"period_ms={period_ms} is not a multiple of the plan's sampling ({h * 1e3:.6g} ms)")
    idx = np.arange(0, t.size, stride)
    X, Xd, Xdd = task.pose(t[idx])
    z, zd, zdd = plan.zeta[idx], plan.zetadot[idx], plan.zetaddot[idx]
    q, _, _ = robot.full_coordinates(X, Xd, Xdd, z, zd, zdd)
    pos = actuator_positions(q)
    pos[:, :3] = np.unwrap(pos[:, :3], axis=0)
    vel = robot.joint_velocities(X, Xd, z, zd)
    steps = np.full(idx.size, int(period_ms))
    if idx[-1] != t.size - 1:       # the path's end is not on the period grid: keep it, shorter step before it
        X1, Xd1, Xdd1 = task.pose(t[-1:])
        q1, _, _ = robot.full_coordinates(X1, Xd1, Xdd1, plan.zeta[-1:], plan.zetadot[-1:], plan.zetaddot[-1:])
        p1 = actuator_positions(q1)
        p1[:, :3] = pos[-1, :3] + np.angle(np.exp(1j * (p1[:, :3] - pos[-1, :3])))
        pos = np.vstack([pos, p1])
        vel = np.vstack([vel, robot.joint_velocities(X1, Xd1, plan.zeta[-1:], plan.zetadot[-1:])])
        last = int(round((t[-1] - t[idx[-1]]) * 1e3))
        steps = np.append(steps, 0)
        steps[-2] = max(last, 1)
        idx = np.append(idx, t.size - 1)
    else:
        steps[-1] = 0
    units = ["rad"] * 3 + ["m"] * 3, ["rad/s"] * 3 + ["m/s"] * 3
    if motor_units:
        turns_per_unit = np.array([gear_ratio / (2 * np.pi)] * 3 + [gear_ratio / screw_pitch_m] * 3)
        pos = np.round(pos * turns_per_unit * counts_per_turn).astype(np.int64)
        vel = vel * turns_per_unit * 60.0
        units = ["qc"] * 6, ["rpm"] * 6
    return {"t": t[idx], "position": pos, "velocity": vel, "time_step_ms": steps, "units": units}


def write_epos2_csv(path, robot, task, plan, *, period_ms: int = 10, motor_units: bool = False, **drive) -> int:
    """Write the EPOS2 points of ``plan`` to the CSV file ``path``; returns the number of rows.

    Header: ``t_s`` then, per actuator, ``<name>_position_<unit>``, ``<name>_velocity_<unit>``,
    ``<name>_time_step_ms``.
    """
    pts = epos2_points(robot, task, plan, period_ms=period_ms, motor_units=motor_units, **drive)
    pu, vu = pts["units"]
    header = ["t_s"]
    for k, name in enumerate(ACTUATOR_NAMES):
        header += [f"{name}_position_{pu[k]}", f"{name}_velocity_{vu[k].replace('/', '_per_')}",
                   f"{name}_time_step_ms"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i in range(pts["t"].size):
            row = [f"{pts['t'][i]:.6f}"]
            for k in range(6):
                p = pts["position"][i, k]
                row += [str(p) if motor_units else f"{p + 0.0:.9g}", f"{pts['velocity'][i, k] + 0.0:.9g}",
                        str(int(pts["time_step_ms"][i]))]
            w.writerow(row)
    return int(pts["t"].size)
