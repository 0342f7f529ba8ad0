"""``crosscheck="pymunk"``: drive the pymunk model (:class:`pkm_env.crosscheck.PymunkDriver`) along the motion.

Each control step, the actuated coordinates of the motion the env performed are prescribed to the pymunk
model at its own step (1e-4 s), and the efforts the engine needed are compared with the analytic inverse
dynamics at the same instants (all but the control-step boundaries, where zetaddot jumps and the effort
is two-valued). Reported in ``info`` (episode so far, the forward-dynamics issue's metric):

- ``crosscheck_effort_rel_diff`` (6,): per actuator, ``max |tau_pymunk - tau_model| / max |tau_model|``
  (the denominator at least 0.1 N m for theta and 1 N for zeta, the forward-dynamics issue's smallest
  peaks: a nearly idle actuator is judged against that scale);
- ``crosscheck_effort_rel_diff_max``: the largest of the six;
- ``crosscheck_pose_gap_mm``, ``crosscheck_pose_gap_deg``: largest distance and angle between the engine's
  end-effector and the task's pose.
"""

from __future__ import annotations

import math

import numpy as np

from ..crosscheck import PymunkDriver
from ..evaluator import quintic_path
from ._core import EFFORT_RATIO_CAP

__all__ = ["PymunkCrossCheck", "ENGINE_DT", "EFFORT_FLOOR"]

#: [N m x3, N x3] smallest denominator of the relative effort difference
EFFORT_FLOOR = np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])

ENGINE_DT = 1e-4     #: [s] pymunk step (the forward-dynamics issue's setting: ~1e-4 relative on efforts)
# 100 solver iterations (not the driver's default 20): the zeta forces jump by up to ~2000 N at every control
# step (430 kg of drive mass), and with 20 iterations the small theta torques then show a ~1e-4 N m transient
# for a few engine steps; at 100 it is below 2e-6 N m.


class PymunkCrossCheck:
    """Runs one :class:`PymunkDriver` alongside env ``i`` of a core (single env only)."""

    def __init__(self, robot, core, iterations: int = 100, engine_robot=None):
        self.robot, self.core = robot, core
        engine_robot = robot if engine_robot is None else engine_robot      # tests pass a perturbed one
        self.sub = int(round(core.dt / ENGINE_DT))
        # the bias must exceed twice the largest effort: efforts up to the ratio cap are measurable
        bias = 2.5 * (EFFORT_RATIO_CAP + 1.0) * robot.params.effort_limit_array
        self.driver = PymunkDriver(engine_robot, dt=ENGINE_DT, iterations=iterations, bias_effort=bias)
        self.offsets = np.arange(1, self.sub + 1) * ENGINE_DT

    def reset(self, i: int) -> None:
        """Place the engine at the env's start state (at rest)."""
        c = self.core
        X0 = c.X0[i]
        z = np.zeros(3)
        q, qd, _ = self.robot.full_coordinates(X0, z, z, c.zeta[i], z, z)
        self.driver.reset(q, qd)
        self.max_diff, self.max_eff = np.zeros(6), np.zeros(6)
        self.gap_mm = self.gap_deg = 0.0
        self.error = None
        self.pending = None

    def step(self, zeta0, zd0, i: int) -> dict:
        """Drive the engine over the step just taken (from ``zeta0, zd0`` (3,) to the core's new state)."""
        c = self.core
        if self.error is None:
            try:
                self._drive(zeta0, zd0, i)
            except ValueError as exc:          # e.g. an effort beyond the measurable range
                self.error = str(exc)
        rel = self.max_diff / np.maximum(self.max_eff, EFFORT_FLOOR)
        out = {"crosscheck_effort_rel_diff": rel, "crosscheck_effort_rel_diff_max": float(rel.max()),
               "crosscheck_pose_gap_mm": self.gap_mm, "crosscheck_pose_gap_deg": self.gap_deg}
        if self.error is not None:
            out = {k: (np.full(6, np.nan) if k == "crosscheck_effort_rel_diff" else math.nan) for k in out}
            out["crosscheck_error"] = self.error
        del c
        return out

    def _drive(self, zeta0, zd0, i):
        c = self.core
        s = self.offsets[:, None]
        v1 = c.zd[i]
        acc = (v1 - zd0) / c.dt
        zeta = zeta0 + zd0 * s + 0.5 * acc * s * s
        zdot = zd0 + acc * s
        zdd = np.broadcast_to(acc, zeta.shape)
        t = (c.step_idx[i] - 1) * c.dt + self.offsets
        X, Xd, Xdd = quintic_path(c.X0[i], c.dX[i], np.asarray(c.T[i]), t)
        q, _, _ = self.robot.full_coordinates(X, Xd, Xdd, zeta, zdot, zdd)
        # the engine runs one sample behind: the driver velocity of a sample needs the next sample, so the
        # step's last sample is driven next time (the boundary sample, where zetaddot jumps, is not compared)
        first = self.pending is None
        seq = q[:-1] if first else np.vstack([self.pending, q[:-1]])
        eff_pm, X_pm = self.driver.drive(seq, lookahead=q[-1])
        self.pending = q[-1]
        # compared: samples 1 .. K-1 of the step; after a reset not the engine's first step, whose
        # velocity jumps from rest to the driver's (a start-up transient of the prescribed-motion method)
        j0 = 1 if first else 0
        m = self.sub - 1 - j0
        eff_pm, X_pm = eff_pm[-m:], X_pm[-m:]
        X, sl = X[j0:-1], slice(j0, -1)
        eff = self.robot.inverse_dynamics(X, Xd[sl], Xdd[sl], zeta[sl], zdot[sl], zdd[sl])
        self.max_diff = np.maximum(self.max_diff, np.abs(eff_pm - eff).max(axis=0))
        self.max_eff = np.maximum(self.max_eff, np.abs(eff).max(axis=0))
        gap = X_pm - X
        self.gap_mm = max(self.gap_mm, float(np.hypot(gap[:, 0], gap[:, 1]).max() * 1e3))
        self.gap_deg = max(self.gap_deg, float(np.degrees(np.abs(gap[:, 2]).max())))
