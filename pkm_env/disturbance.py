"""The paper's disturbance study (section 5, SPEC section 6): a plan simulated under a moment on alpha.

The plan (the task's ``X(t)`` and the planned ``zeta(t)``) is turned into actuator references and
inverse-dynamics feed-forward (:mod:`pkm_env.control`); the robot, started on the plan's first state, is
simulated by :func:`pkm_env.simulation.forward_dynamics` under the saturated tracking controller and a
constant moment ``params.disturbance_moment`` (-0.3 N m, towards the singularity on ``rotate-singular``)
on the end-effector for the whole motion. The errors are those of the simulated pose against the
planned one at every plan sample: position ``|[x, y] - [x, y]_plan|`` in mm, orientation
``|alpha - alpha_plan|`` in degrees.

If the simulated robot reaches a type II singularity (or a solve fails) the run stops there (see
:mod:`pkm_env.simulation`); the plan has then failed under the disturbance and every ``disturbed_*``
value is ``inf`` (not NaN: it is a result, not missing data). ``events`` says what happened.

Speed: fixed-step RK4 at 2 ms (every stage on a 1 ms plan sample), errors compared every 2 ms; about
0.2 s of wall time per simulated second on one core. With the 10 Hz controller the 2 ms and 0.5 ms
steps agree to about 1e-5 relative in the errors (tests check it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import as_batch
from .control import TrackingController
from .errors import InvalidInputError
from .simulation import Trajectory, consistent_state, forward_dynamics

__all__ = ["DisturbanceResult", "simulate_disturbed", "DISTURBED_KEYS"]

#: [s] RK4 step of the study: 2 ms, so that every stage falls on a 1 ms plan sample (no interpolation)
_DEFAULT_STEP = 2e-3

DISTURBED_KEYS = ("disturbed_final_error_mm", "disturbed_final_error_deg",
                  "disturbed_max_error_mm", "disturbed_max_error_deg")


@dataclass(frozen=True)
class DisturbanceResult:
    """Outcome of :func:`simulate_disturbed`.

    Attributes
    ----------
    t : (K,) [s] simulated times: every ``stride``-th plan sample and the last (fewer if a stopping event
        cut the run short)
    X : (K, 3) [m, m, rad] simulated pose; ``X_plan`` (K, 3) the planned one at the same times
    error_mm, error_deg : (K,) position error [mm] and orientation error [deg]
    events : tuple of :class:`pkm_env.simulation.SimulationEvent`
    completed : bool
    moment : float [N m] the disturbance applied on alpha
    trajectory : :class:`pkm_env.simulation.Trajectory` with the full state and the applied efforts

    """

    t: np.ndarray
    X: np.ndarray
    X_plan: np.ndarray
    error_mm: np.ndarray
    error_deg: np.ndarray
    events: tuple
    completed: bool
    moment: float
    trajectory: Trajectory

    def as_dict(self) -> dict:
        """The four ``disturbed_*`` scores of SPEC section 6 (mm, deg); ``inf`` if the run stopped early."""
        if not self.completed:
            return {k: math.inf for k in DISTURBED_KEYS}
        return {"disturbed_final_error_mm": float(self.error_mm[-1]),
                "disturbed_final_error_deg": float(self.error_deg[-1]),
                "disturbed_max_error_mm": float(np.max(self.error_mm)),
                "disturbed_max_error_deg": float(np.max(self.error_deg))}


def simulate_disturbed(robot, t, X, Xdot, Xddot, zeta, zetadot, zetaddot, *, moment=None,
                       max_step: float | None = None, singular_tol: float = 1e-3) -> DisturbanceResult:
    """Simulate a plan under the tracking controller and a constant moment on alpha.

    Parameters
    ----------
    robot : pkm_env.Robot
    t : (N,) array_like [s], uniformly spaced (the plan's 1 ms samples)
    X, Xdot, Xddot : (N, 3) array_like [m, m, rad] and rates: the task's path
    zeta, zetadot, zetaddot : (N, 3) array_like [m] and rates: the plan
    moment : float [N m], optional
        Moment on alpha; default ``robot.params.disturbance_moment`` (-0.3 N m). 0 gives the undisturbed
        tracking error.
    max_step : float [s], optional
        RK4 step; default 2 ms. The pose is compared with the plan every ``round(max_step / spacing)``
        samples (and at the last one).
    singular_tol : float
        ``kappa_inv`` below which the run stops (see :mod:`pkm_env.simulation`).

    Returns
    -------
    DisturbanceResult

    """
    params = robot.params
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidInputError(f"t: expected a 1-D array of >= 2 times, got shape {t.shape}")
    n = t.size
    arrs = {}
    for name, v in [("X", X), ("Xdot", Xdot), ("Xddot", Xddot), ("zeta", zeta), ("zetadot", zetadot),
                    ("zetaddot", zetaddot)]:
        a = as_batch(name, v, (3,))
        if a.shape != (n, 3):
            raise InvalidInputError(f"{name}: expected shape ({n}, 3) to match t, got {a.shape}")
        arrs[name] = a
    moment = params.disturbance_moment if moment is None else float(moment)
    if not math.isfinite(moment):
        raise InvalidInputError(f"moment must be a finite number of N m, got {moment!r}")
    controller = TrackingController.from_plan(params, t, arrs["X"], arrs["Xdot"], arrs["Xddot"], arrs["zeta"],
                                              arrs["zetadot"], arrs["zetaddot"])
    q0, qd0 = consistent_state(params, arrs["X"][0], arrs["zeta"][0], arrs["Xdot"][0], arrs["zetadot"][0])
    h = float(np.mean(np.diff(t)))
    step = _DEFAULT_STEP if max_step is None else float(max_step)
    stride = max(1, int(round(step / h))) if step >= h else 1
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    traj = forward_dynamics(params, t[idx], q0, qd0, controller, np.array([0.0, 0.0, moment]),
                            max_step=step, singular_tol=singular_tol)
    k = traj.t.size
    X_plan = arrs["X"][idx[:k]]
    d = traj.X - X_plan
    err_mm = 1000.0 * np.hypot(d[:, 0], d[:, 1])
    err_deg = np.rad2deg(np.abs(np.pi - np.mod(np.pi - d[:, 2], 2.0 * np.pi)))
    return DisturbanceResult(traj.t, traj.X, X_plan, err_mm, err_deg, traj.events, traj.completed, moment, traj)
