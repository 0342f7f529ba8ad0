"""The one score function of the project (SPEC section 6): a motion zeta(t) along a task, judged.

The environment, the planners, the report and the tests all call :func:`score_motion`; nothing else
defines what "feasible" or "peak effort" means. Each limit holds with the one tolerance of
:mod:`pkm_env.limits` (round-off only), shared with the environment's running scores and terminations.

A singularity crossing is judged by the sign of ``det(A_hat)`` between consecutive samples, never by
the sampled efforts: the effort is unbounded at the crossing but only within ~1 ms of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import as_batch, check_finite
from .disturbance import simulate_disturbed
from .errors import InvalidInputError
from .limits import LIMIT_FACTOR

__all__ = ["Scores", "SCORE_KEYS", "score_motion", "MAX_SAMPLE_SPACING"]

#: keys of :meth:`Scores.as_dict`, exactly those of SPEC sections 6 and 7
SCORE_KEYS = ("peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity", "stroke_ok", "speed_ok",
              "singularity_crossing", "disturbed_final_error_mm", "disturbed_final_error_deg",
              "disturbed_max_error_mm", "disturbed_max_error_deg")
_DISTURBED_KEYS = SCORE_KEYS[7:]
#: [s] the coarsest sampling accepted (SPEC section 6: 1 ms or finer)
MAX_SAMPLE_SPACING = 1e-3


@dataclass(frozen=True, eq=False)
class Scores:
    """Scores of one motion (SPEC section 6) plus a per-sample breakdown for plots.

    Attributes
    ----------
    peak_effort_ratio : float
        max over time and actuators of ``|tau_k| / limit_k`` (inf at an unreachable sample).
    feasible : bool
        ``peak_effort_ratio <= 1``, stroke and speed respected (each with the tolerance of
        :mod:`pkm_env.limits`), no singularity crossing, all reachable.
    min_rigidity, mean_rigidity : float
        Of kappa_inv along the motion (0 at unreachable samples).
    stroke_ok, speed_ok, singularity_crossing, reachable : bool
    disturbed : dict
        The four ``disturbed_*`` values (mm, deg); NaN when not simulated.
    t : (N,) ndarray [s]
    efforts : (N, 6) ndarray, Theta order [N m x3, N x3] (inf where unreachable)
    effort_ratio : (N, 6) ndarray, ``|efforts| / limits``
    rigidity : (N,) ndarray, kappa_inv
    det_A_hat : (N,) ndarray [m^5], signed (NaN where unreachable)
    joint_speed_ratio : (N, 6) ndarray, ``|Thetadot| / speed limits``

    """

    peak_effort_ratio: float
    feasible: bool
    min_rigidity: float
    mean_rigidity: float
    stroke_ok: bool
    speed_ok: bool
    singularity_crossing: bool
    reachable: bool
    disturbed: dict
    t: np.ndarray
    efforts: np.ndarray
    effort_ratio: np.ndarray
    rigidity: np.ndarray
    det_A_hat: np.ndarray
    joint_speed_ratio: np.ndarray
    disturbance_result: object = None

    def as_dict(self) -> dict:
        """The scores with exactly the keys :data:`SCORE_KEYS` (Python floats and bools)."""
        out = {"peak_effort_ratio": float(self.peak_effort_ratio), "feasible": bool(self.feasible),
               "min_rigidity": float(self.min_rigidity), "mean_rigidity": float(self.mean_rigidity),
               "stroke_ok": bool(self.stroke_ok), "speed_ok": bool(self.speed_ok),
               "singularity_crossing": bool(self.singularity_crossing)}
        out.update({k: float(self.disturbed.get(k, math.nan)) for k in _DISTURBED_KEYS})
        return out


def _check_times(t: np.ndarray, duration: float, start_time: float = 0.0) -> None:
    if t.ndim != 1 or t.size < 2:
        raise InvalidInputError(f"t: expected shape (N,) with N >= 2, got {t.shape}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise InvalidInputError("t: must be strictly increasing")
    if np.max(dt) > MAX_SAMPLE_SPACING * (1 + 1e-6):
        raise InvalidInputError(f"t: spacing must be <= {MAX_SAMPLE_SPACING} s, got {np.max(dt):.3g} s")
    if abs(t[0] - start_time) > 1e-9 or abs(t[-1] - duration) > 1e-9:
        raise InvalidInputError(f"t: must run from {start_time:.6g} s to the task's duration {duration} s, "
                                f"got {t[0]:.6g} .. {t[-1]:.6g} s")


def score_motion(robot, task, t, zeta, zetadot, zetaddot, *, disturbance: bool = True,
                 moment: float | None = None, start_time: float = 0.0) -> Scores:
    """Score a motion of the redundant joints along a task (SPEC section 6).

    Parameters
    ----------
    robot : Robot
    task : Task
        Gives the end-effector path ``X(t)`` via ``task.pose``.
    t : (N,) array_like, [s]
        Uniform or not, spacing <= 1 ms, from ``start_time`` (0: the whole path) to ``task.duration``.
    zeta, zetadot, zetaddot : (N, 3) array_like, [m], [m/s], [m/s^2]
        The motion of the redundant joints at ``t`` (assumed consistent; not re-integrated).
    disturbance : bool
        Also simulate the plan under the paper's disturbance with
        :func:`pkm_env.disturbance.simulate_disturbed` (forward dynamics: slow). False: disturbed_* NaN.
    moment : float, optional
        [N m] disturbance moment on alpha; default ``robot.params.disturbance_moment``.
    start_time : float
        [s] where the motion starts: 0 for a whole task; later for the rest of a task planned from a
        mid-episode state (judged from there on; the disturbance study needs the whole path).

    Returns
    -------
    Scores

    Raises
    ------
    InvalidInputError
        On bad shapes, non-finite entries or a time grid that is not 0..duration at <= 1 ms.
    ImportError
        If ``disturbance=True`` and :mod:`pkm_env.disturbance` is not available.

    """
    try:
        t = np.array(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"t: expected a numeric array of shape (N,), got {t!r}") from exc
    check_finite("t", t)
    start_time = float(start_time)
    if not (math.isfinite(start_time) and 0.0 <= start_time < task.duration):
        raise InvalidInputError(f"start_time must be in [0, {task.duration}) s (the task's duration), "
                                f"got {start_time!r}")
    if disturbance and start_time != 0.0:
        raise InvalidInputError("disturbance=True needs the whole path (start_time = 0), "
                                f"got start_time={start_time!r}")
    _check_times(t, task.duration, start_time)
    n = t.size
    arrs = []
    for name, v in (("zeta", zeta), ("zetadot", zetadot), ("zetaddot", zetaddot)):
        a = as_batch(name, v, (3,))
        if a.shape != (n, 3):
            raise InvalidInputError(f"{name}: expected shape ({n}, 3) to match t, got {a.shape}")
        arrs.append(a)
    zeta, zetadot, zetaddot = arrs
    p = robot.params
    X, Xd, Xdd = task.pose(t)

    stroke_ok = bool(np.all(np.abs(zeta) <= p.zeta_max * LIMIT_FACTOR))
    reach = np.all(robot.reachability_margin(X, zeta) >= 0.0, axis=-1)
    efforts = np.full((n, 6), np.inf)
    rigidity = np.zeros(n)
    det = np.full(n, np.nan)
    speed_ratio = np.full((n, 6), np.inf)
    if np.any(reach):
        r = reach
        efforts[r] = robot.inverse_dynamics(X[r], Xd[r], Xdd[r], zeta[r], zetadot[r], zetaddot[r])
        rigidity[r] = robot.rigidity(X[r], zeta[r])
        det[r] = robot.det_A_hat(X[r], zeta[r])
        speed_ratio[r] = np.abs(robot.joint_velocities(X[r], Xd[r], zeta[r], zetadot[r])) / p.speed_limit_array
    # the zeta speeds are known even where a chain cannot close
    speed_ratio[:, 3:] = np.abs(zetadot) / p.speed_limit_array[3:]
    effort_ratio = np.abs(efforts) / p.effort_limit_array
    reachable = bool(np.all(reach))
    sg = np.sign(det)
    crossing = bool(np.any(sg == 0) or np.any(sg[1:] * sg[:-1] < 0))   # NaN compares False: judged by reachable
    speed_ok = bool(np.all(speed_ratio <= LIMIT_FACTOR))
    peak = float(np.max(effort_ratio))
    feasible = bool(peak <= LIMIT_FACTOR and stroke_ok and speed_ok and not crossing and reachable)
    disturbed = {k: math.nan for k in _DISTURBED_KEYS}
    result = None
    if disturbance:
        if not reachable:
            disturbed = {k: math.inf for k in _DISTURBED_KEYS}
        else:
            result = simulate_disturbed(robot, t, X, Xd, Xdd, zeta, zetadot, zetaddot, moment=moment)
            d = result.as_dict()
            disturbed = {k: float(d[k]) for k in _DISTURBED_KEYS}
    for a in (t, efforts, effort_ratio, rigidity, det, speed_ratio):
        a.setflags(write=False)
    return Scores(peak, feasible, float(np.min(rigidity)), float(np.mean(rigidity)), stroke_ok, speed_ok,
                  crossing, reachable, disturbed, t, efforts, effort_ratio, rigidity, det, speed_ratio, result)
