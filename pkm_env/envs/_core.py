"""Batched state and step of the 3PRRR environment, shared by the single env and the vector env.

One :class:`Core` holds ``n`` environments as arrays over a leading axis; :class:`Redundant3PRRR` uses
``n = 1`` and :class:`Redundant3PRRRVectorEnv` ``n = num_envs``, so both compute with the same code and
agree step for step. A step is four named stages, the same in both backends (numpy here, numba in
:mod:`pkm_env.envs._numba_step`): :meth:`Core.apply_action` (the zeta ramp of the command),
:meth:`Core.evaluate_substeps` (the robot at the sub-samples, by the evaluator
:mod:`pkm_env.evaluator`), :meth:`Core.accumulate_scores` (the episode's running scores) and
:meth:`Core.reward` (:func:`pkm_env.envs._reward.reward_terms`, the one reward function of both backends).

Zeta motion within a control step of ``dt`` (SPEC section 3: 430 kg of reflected drive mass per axis, so
a velocity jump would need an infinite force): the commanded velocity ``v1`` is reached linearly from the
previous one ``v0``, i.e. a constant ``zetaddot = (v1 - v0) / dt``, and the robot is evaluated at the
``K = dt / 1 ms`` sub-samples ``t_k + j dt / K``, ``j = 1..K``.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from ..errors import InvalidInputError
from ..evaluator import evaluate, quintic_path, robot_constants
from ..execution import check_dt
from ..limits import LIMIT_FACTOR
from ..task_bank import COL_DURATION, COL_START_ZETA, COL_X_END, COL_X_START
from . import _reward
from ._core_observation import (
    EFFORT_RATIO_CAP,
    OBS_SIZE,
    PREVIEW_TIMES,
    ObservationMixin,
    observation_bounds,
)
from ._core_outputs import STEP_KEYS, info_arrays, info_row
from ._core_scores import ScoresMixin
from ._reward import DEFAULT_REWARD_WEIGHTS, check_weights
from ._task_slots import TaskSlots
from .action_modes import (
    DEFAULT_ACTION_MODE,
    KAPPA_GUARD,
    REACH_GUARD,
    AccelerationMode,
    check_action_mode,
    check_force_margin,
)
from .observations import DEFAULT_OBSERVATION, check_observation, includes

__all__ = ["Core", "DEFAULT_REWARD_WEIGHTS", "OBS_SIZE", "PREVIEW_TIMES", "EFFORT_RATIO_CAP", "ActionRamp",
           "SubSamples", "numba_available", "check_weights", "observation_bounds", "STEP_KEYS"]

#: [s] sub-sample spacing: the SPEC section 6 sampling of the scores
SUB_DT = 1e-3
_T_EPS = 1e-9
try:  # the optional compiled step (extra "fast"); PKM_ENV_BACKEND=numpy forces the numpy code
    if os.environ.get("PKM_ENV_BACKEND", "").lower() == "numpy":
        raise ImportError
    from ..evaluator.interval_nb import interval_nb as _interval_nb
    from . import _numba_step as _nb
    from . import _numba_vector as _nbv
except ImportError:
    _nb = _nbv = _interval_nb = None


def numba_available() -> bool:
    """True when the compiled backend (extra ``fast``) is in use (not disabled by ``PKM_ENV_BACKEND=numpy``)."""
    return _nb is not None


class ActionRamp(NamedTuple):
    """Stage 1 of a step, :meth:`Core.apply_action`: the zeta command and its ramp, each (n, 3) unless noted."""

    clipped: np.ndarray     #: (n,) int, action entries clipped to [-1, 1]
    v0: np.ndarray          #: [m/s] zetadot at the step's start
    v1: np.ndarray          #: [m/s] the command, reached at the step's end
    acc: np.ndarray         #: [m/s^2] the constant zetaddot of the step


class SubSamples(NamedTuple):
    """Stage 2 of a step, :meth:`Core.evaluate_substeps`: the robot at the K sub-samples of every env."""

    t: np.ndarray           #: (n, K) [s]
    zeta: np.ndarray        #: (n, K, 3) [m]
    zetadot: np.ndarray     #: (n, K, 3) [m/s]
    reach: np.ndarray       #: (n, K) bool
    ratio: np.ndarray       #: (n, K, 6) |effort| / limit (inf if unreachable or singular)
    r0: np.ndarray          #: (n, 6) ratios of the t = 0 sample on a first step, else 0
    ratio_act: np.ndarray   #: (n, 6) the step's maximum ratio per actuator
    kappa: np.ndarray       #: (n, K) kappa_inv (0 if unreachable)
    det: np.ndarray         #: (n, K) det(A_hat) / l3^3 (NaN if unreachable)
    margin: np.ndarray      #: (n, K, 3) [m] reach margins
    theta_ratio: np.ndarray  #: (n, K, 3) |thetadot| / limit (NaN if unreachable)
    crossing: np.ndarray    #: (n, K) bool, det(A_hat) changed sign (or is 0) at the sub-sample


class Core(ObservationMixin, ScoresMixin):
    """``n`` environments as arrays (see the module docstring). Not a public class."""

    def __init__(self, params, n: int, dt: float, rigidity_threshold: float, reward_weights: dict,
                 record: bool, action_mode: str = DEFAULT_ACTION_MODE, observation: str = DEFAULT_OBSERVATION,
                 force_margin: float | None = None):
        self.params = params
        self.observation_set = check_observation(observation)
        #: which appended entries the set holds (fixed per env: not re-derived at every step)
        self._with_lookahead = includes(observation, "lookahead")
        self._with_horizon = includes(observation, "horizon")
        self.kc = robot_constants(params)
        self.n = n
        self.dt, self.K = check_dt(dt)
        self.action_mode = check_action_mode(action_mode)
        self.force_margin = check_force_margin(force_margin, self.action_mode)
        self.accel = AccelerationMode(params, self.dt, self.force_margin) if action_mode == "acceleration" else None
        self._acc, self._infeasible = np.zeros((n, 3)), np.zeros(n, bool)
        if self.accel is not None:      # the constants of evaluator.interval_nb.interval_nb (its AM_FIELDS)
            am = self.accel
            self._am = np.concatenate([[self.dt, am.vmax, am.decel, am.amax, am.zmax], am.fmax, am.viscous,
                                       [REACH_GUARD, KAPPA_GUARD]])
            self._kv_nf = np.array(robot_constants(am.params))      # the robot without friction
        self.offsets = np.arange(1, self.K + 1) * SUB_DT
        self.offsets[-1] = self.dt
        self.offsets2 = self.offsets[:, None] ** 2 * 0.5
        self.offsets_c = self.offsets[:, None]
        self.vmax = params.zeta_speed_limit
        self.rigidity_threshold = float(rigidity_threshold)
        self.w = reward_weights
        self.record = record
        self.preview = np.concatenate([[0.0], PREVIEW_TIMES])
        z3 = np.zeros((n, 3))
        self.zeta, self.zd = z3.copy(), z3.copy()
        self.step_idx = np.zeros(n, dtype=np.int64)
        self.X0, self.dX, self.T = z3.copy(), z3.copy(), np.ones(n)
        self.tasks = TaskSlots(n)
        self.kappa = np.zeros(n)
        self.det = np.zeros(n)
        self.margin = np.zeros((n, 3))
        self.ratio = np.zeros((n, 6))
        self.L0 = np.zeros((n, 6, 3))               # efforts at t = 0 per unit zetaddot (rest, no velocity)
        self.clipped_total = np.zeros(n, dtype=np.int64)
        # running scores over the 1 ms samples with t <= duration (SPEC section 6)
        self.s_peak, self.s_kmin, self.s_ksum = np.zeros(n), np.zeros(n), np.zeros(n)
        self.s_count = np.zeros(n, dtype=np.int64)
        self.s_stroke, self.s_speed = np.ones(n, bool), np.ones(n, bool)
        self.s_cross, self.s_reach = np.zeros(n, bool), np.ones(n, bool)
        self.zeta_hist = self.v_hist = None
        if record:
            self._grow_history(math.ceil(3.0 / self.dt))      # the longest built-in task; grows if needed
        self.backend = "numba" if _nb is not None else "numpy"
        self.sc = _reward.step_constants(self.dt, self.vmax, self.rigidity_threshold, EFFORT_RATIO_CAP, reward_weights)
        self._kv, self._sv = np.array(self.kc), np.array(self.sc)      # the compiled kernels' arguments
        # rows padded: a row stride of a multiple of 4 KiB (n = 1024) made the step's writes conflict in the cache
        self._O = np.zeros((len(STEP_KEYS), n + 8))[:, :n]
        self._lo, self._hi = observation_bounds()
        self._dummy_hist = np.zeros((n, 1, 3))

    def set_robot(self, params) -> None:
        """Integrate and score on ``params`` from the next reset on (the true robot of a model error).

        The acceleration mode's admissible interval keeps the robot the core was made with (the nominal
        one, the controller's model); geometry and limits must be the same (only the dynamics differ).
        """
        if params is self.params:
            return
        self.params = params
        self.kc = robot_constants(params)
        self._kv = np.array(self.kc)

    # ----------------------------------------------------------------- reset
    def _grow_history(self, steps: int):
        size = steps + 2
        if self.zeta_hist is None or self.zeta_hist.shape[1] < size:
            zh, vh = np.zeros((self.n, size, 3)), np.zeros((self.n, size, 3))
            if self.zeta_hist is not None:
                m = self.zeta_hist.shape[1]
                zh[:, :m], vh[:, :m] = self.zeta_hist, self.v_hist
            self.zeta_hist, self.v_hist = zh, vh

    def reset(self, idx: np.ndarray, tasks: list, start_zeta=None):
        """Put the envs ``idx`` (int array) at the start of ``tasks`` (one per index), at rest.

        ``start_zeta`` (len(idx), 3) [m]: start there instead of at the tasks' ``start_zeta`` (validated
        by the caller).
        """
        distinct = {id(t): t for t in tasks}
        rows = list(distinct.values()) if len(distinct) == 1 else tasks     # one task for all: broadcast
        self.X0[idx] = np.array([t.X_start for t in rows])
        self.dX[idx] = np.array([t.X_end - t.X_start for t in rows])
        self.T[idx] = np.array([t.duration for t in rows])
        z0 = np.array([t.start_zeta for t in rows]) if start_zeta is None else np.asarray(start_zeta, float)
        z0 = np.broadcast_to(z0, (len(idx), 3))
        for i, t in zip(idx, tasks):
            self.tasks[i] = t
        self._reset_rest(idx, z0)

    def reset_rows(self, idx: np.ndarray, bank, rows: np.ndarray):
        """:meth:`reset` to the tasks of the rows ``rows`` (m,) int64 of ``bank`` (a ``TaskBank``), no Task built.

        With the compiled backend one call (:func:`._numba_vector.reset_rows_nb`) for all the envs ``idx``
        (m,) int64; the same state, bit for bit, as :meth:`reset` with the rows' ``Task`` objects.
        """
        self.tasks.set_rows(idx, rows, bank)
        R = bank.array
        if self.backend != "numba":
            g = R[rows]
            xs = g[:, COL_X_START:COL_X_START + 3]
            self.X0[idx], self.dX[idx] = xs, g[:, COL_X_END:COL_X_END + 3] - xs
            self.T[idx] = g[:, COL_DURATION]
            return self._reset_rest(idx, g[:, COL_START_ZETA:COL_START_ZETA + 3])
        _nbv.reset_rows_nb(self._kv, R, rows, idx, self.params.zeta_max * LIMIT_FACTOR, self.X0, self.dX, self.T,
                           self.zeta, self.zd, self.step_idx, self.ratio, self.clipped_total, self.L0, self.kappa,
                           self.det, self.margin, self.s_peak, self.s_kmin, self.s_ksum, self.s_count, self.s_stroke,
                           self.s_speed, self.s_cross, self.s_reach)
        if self.record:
            self._record_start(idx)

    def _reset_rest(self, idx, z0):
        """The rest of a reset once the path (X0, dX, T) of the envs ``idx`` is set: zeta ``z0`` (m, 3), at rest."""
        self.zeta[idx] = z0
        self.zd[idx] = 0.0
        self.step_idx[idx] = 0
        self.ratio[idx] = 0.0
        self.clipped_total[idx] = 0
        # t = 0: at rest, efforts are linear in zetaddot; evaluate for the three unit accelerations
        m = len(idx)
        if self.backend == "numba":
            L0, reach, d2 = np.empty((m, 6, 3)), np.empty(m, bool), np.empty((m, 3))
            kappa, det = np.empty(m), np.empty(m)
            _nb.rest_nb(self._kv, self.X0[idx], np.ascontiguousarray(z0), L0, reach, kappa, det, d2)
            margin = self._margin(d2)
        else:
            X = np.repeat(self.X0[idx][:, None, :], 3, axis=1)
            zero = np.zeros((m, 3, 3))
            zeta = np.repeat(z0[:, None, :], 3, axis=1)
            ev = evaluate(self.params, X, zero, zero, zeta, zero, np.broadcast_to(np.eye(3), (m, 3, 3)))
            reach, L0, det, margin = ev.reachable[:, 0], np.swapaxes(ev.efforts, 1, 2), ev.det[:, 0], ev.margin[:, 0]
            kappa = np.where(reach, ev.kappa[:, 0], 0.0)
        self.L0[idx] = L0
        self.kappa[idx] = kappa
        self.det[idx] = det
        self.margin[idx] = margin
        self.s_peak[idx] = 0.0
        self.s_kmin[idx] = self.kappa[idx]
        self.s_ksum[idx] = self.kappa[idx]
        self.s_count[idx] = 1
        self.s_stroke[idx] = np.all(np.abs(z0) <= self.params.zeta_max * LIMIT_FACTOR, axis=-1)
        self.s_speed[idx] = True
        self.s_cross[idx] = self.det[idx] == 0.0
        self.s_reach[idx] = reach
        if self.record:
            self._record_start(idx)

    def _record_start(self, idx):
        """The first entry of the motion record of the envs ``idx`` (after their reset)."""
        self._grow_history(int(np.max(np.ceil(self.T[idx] / self.dt - _T_EPS))))
        self.zeta_hist[idx, 0] = self.zeta[idx]
        self.v_hist[idx, 0] = 0.0

    def _margin(self, d2):
        d = np.sqrt(d2)
        return np.minimum(d - self.kc.reach_min, self.kc.reach_max - d)

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray) -> np.ndarray:
        """Advance every env by one control step with ``action`` (n, 3) (finite; clipped here).

        Returns a (len(STEP_KEYS), n) float array (a buffer reused by the next step): ``reward``,
        ``terminated``, ``truncated``, the reward terms, the cost terms and diagnostics, in the order of
        :data:`STEP_KEYS` (see :meth:`info_arrays`).
        """
        if self.backend == "numba":
            acc_mode = self.accel is not None
            if acc_mode:                # stage 1 of the acceleration mode: the admissible interval
                _interval_nb(self._kv_nf, self.offsets, action, self.zeta, self.zd, self.step_idx, self.X0, self.dX,
                             self.T, self._am, self._acc, self._infeasible)
                self._O[-1] = self._infeasible
            _nb.step_nb(self._kv, self._sv, self.offsets, action, self.zeta, self.zd, self.step_idx, self.X0,
                        self.dX, self.T, self.kappa, self.det,
                        self.margin, self.ratio, self.L0, self.clipped_total, self.s_peak, self.s_kmin,
                        self.s_ksum, self.s_count, self.s_stroke, self.s_speed, self.s_cross, self.s_reach,
                        self.record, self.zeta_hist if self.record else self._dummy_hist,
                        self.v_hist if self.record else self._dummy_hist, self._O, acc_mode, self._acc)
            return self._O
        out = self._step_numpy(action)
        for j, key in enumerate(STEP_KEYS):
            self._O[j] = out[key]
        return self._O

    info_arrays = staticmethod(info_arrays)
    info_row = staticmethod(info_row)

    def _step_numpy(self, action: np.ndarray) -> dict:
        """The step in numpy (the reference for the numba backend): the four stages."""
        ramp = self.apply_action(action)
        sub = self.evaluate_substeps(ramp)
        kmin_before = self.s_kmin.copy()
        self.accumulate_scores(sub)
        # the episode ends where the scores fail: at a sub-sample of the path (t <= duration) outside the
        # stroke (with the tolerance of pkm_env.limits) or where a chain cannot close
        valid = sub.t <= self.T[:, None] + _T_EPS
        stroke_exit = (valid[..., None] & (np.abs(sub.zeta) > self.params.zeta_max * LIMIT_FACTOR)).any(axis=(1, 2))
        unreachable = (valid & ~sub.reach).any(-1)
        # new state
        self.det[:] = sub.det[:, -1]
        self.zeta[:] = sub.zeta[:, -1]
        self.zd[:] = ramp.v1
        self.kappa[:] = sub.kappa[:, -1]
        self.margin[:] = sub.margin[:, -1]
        self.ratio[:] = np.minimum(sub.ratio_act, EFFORT_RATIO_CAP)
        self.step_idx += 1
        if self.record:
            j = np.minimum(self.step_idx, self.zeta_hist.shape[1] - 1)
            self.zeta_hist[np.arange(self.n), j] = self.zeta
            self.v_hist[np.arange(self.n), j] = ramp.v1
        terminated = stroke_exit | unreachable
        truncated = ~terminated & (self.step_idx * self.dt >= self.T - _T_EPS)
        out = {"terminated": terminated, "truncated": truncated, "stroke_exit": stroke_exit,
               "unreachable": unreachable}
        with np.errstate(invalid="ignore"):
            drop = kmin_before - self.s_kmin
        out.update(self.reward(ramp, sub, terminated, np.where(np.abs(drop) < np.inf, drop, 0.0)))
        out.update({"action_clipped": ramp.clipped, "action_clipped_total": self.clipped_total.copy(),
                    "t": self.step_idx * self.dt, "action_infeasible": self._infeasible.copy()})
        return out

    def apply_action(self, action: np.ndarray) -> ActionRamp:
        """Stage 1: clip ``action`` (n, 3) and ramp zetadot linearly to the command over the step."""
        a = np.clip(action, -1.0, 1.0)
        clipped = np.count_nonzero(a != action, axis=-1)
        self.clipped_total += clipped
        v0 = self.zd.copy()
        if self.accel is not None:      # action_mode="acceleration": zetaddot inside the admissible interval
            acc, self._infeasible[:] = self.accelerations(a)
            return ActionRamp(clipped, v0, v0 + acc * self.dt, acc)
        v1 = a * self.vmax
        return ActionRamp(clipped, v0, v1, (v1 - v0) / self.dt)

    def accelerations(self, a: np.ndarray):
        """``action_mode="acceleration"``: the zetaddot (n, 3) [m/s^2] that ``a`` (n, 3) in [-1, 1] selects.

        The interval holds at the step's start and its K sub-samples. Returns ``(zetaddot, infeasible)``,
        infeasible (n,) bool: the force limit is not guaranteed (``AccelerationMode.interval``).
        """
        s = np.concatenate([[0.0], self.offsets])
        X, Xd, Xdd = quintic_path(self.X0, self.dX, self.T, (self.step_idx * self.dt)[:, None] + s)
        acc, guaranteed = self.accel.accelerations(a, self.zeta, self.zd, X, Xd, Xdd, s)
        return acc, ~guaranteed

    def evaluate_substeps(self, ramp: ActionRamp) -> SubSamples:
        """Stage 2: the zeta motion and the robot (:func:`pkm_env.evaluator.evaluate`) at the K sub-samples."""
        v0, acc = ramp.v0, ramp.acc
        z = self.zeta[:, None, :] + v0[:, None, :] * self.offsets_c + acc[:, None, :] * self.offsets2
        zdv = v0[:, None, :] + acc[:, None, :] * self.offsets_c
        zdd = np.broadcast_to(acc[:, None, :], z.shape)
        t = (self.step_idx * self.dt)[:, None] + self.offsets                     # (n, K)
        X, Xd, Xdd = quintic_path(self.X0, self.dX, self.T, t)
        ev = evaluate(self.params, X, Xd, Xdd, z, zdv, zdd)
        inv_lim = self.kc.inv_effort_limits
        reach = ev.reachable                                                       # (n, K)
        with np.errstate(invalid="ignore"):
            ratio = np.abs(ev.efforts) * inv_lim                                   # (n, K, 6)
        ratio = np.where(reach[..., None], ratio, np.inf)
        first = self.step_idx == 0
        if first.any():     # the t = 0 sample, evaluated with this step's zetaddot
            r0 = np.abs(np.einsum("nij,nj->ni", self.L0, acc)) * inv_lim
            r0 = np.where(first[:, None], r0, 0.0)
        else:
            r0 = np.zeros((self.n, 6))
        ratio_act = np.maximum(ratio.max(axis=1), r0)                              # (n, 6)
        kappa = np.where(reach, ev.kappa, 0.0)
        signs = np.sign(np.concatenate([self.det[:, None], ev.det], axis=1))
        cross = (signs[:, 1:] == 0) | (signs[:, 1:] * signs[:, :-1] < 0)           # (n, K)
        tdr = np.where(reach[..., None], np.abs(ev.theta_dot) * self.kc.inv_theta_speed_limits, np.nan)
        return SubSamples(t, z, zdv, reach, ratio, r0, ratio_act, kappa, ev.det, ev.margin, tdr, cross)

    def accumulate_scores(self, sub: SubSamples) -> None:
        """Stage 3: the episode's running scores over the sub-samples with t <= duration (SPEC section 6)."""
        valid = sub.t <= self.T[:, None] + _T_EPS
        if valid.all():
            self.s_peak[:] = np.maximum(self.s_peak, sub.ratio_act.max(-1))
        else:
            vpeak = np.where(valid[..., None], sub.ratio, 0.0).max(axis=(1, 2))
            self.s_peak[:] = np.maximum(self.s_peak, np.maximum(vpeak, np.max(sub.r0, axis=-1)))
        self.s_kmin[:] = np.minimum(self.s_kmin, np.where(valid, sub.kappa, np.inf).min(-1))
        self.s_ksum += np.where(valid, sub.kappa, 0.0).sum(-1)
        self.s_count += valid.sum(-1)
        zmax = self.params.zeta_max
        self.s_stroke &= ~(valid[..., None] & (np.abs(sub.zeta) > zmax * LIMIT_FACTOR)).any(axis=(1, 2))
        sp_ok = (sub.theta_ratio <= LIMIT_FACTOR).all(-1)
        sp_ok &= (np.abs(sub.zetadot) <= self.vmax * LIMIT_FACTOR).all(-1)
        self.s_speed &= ~(valid & ~sp_ok).any(-1)
        self.s_cross |= (valid & sub.crossing).any(-1)
        self.s_reach &= ~(valid & ~sub.reach).any(-1)

    def reward(self, ramp: ActionRamp, sub: SubSamples, terminated: np.ndarray, kmin_drop: np.ndarray) -> dict:
        """Stage 4: the reward, its terms, the cost and the step's diagnostics (:func:`_reward.reward_terms`).

        ``kmin_drop`` (n,): the fall of the episode's running minimum rigidity in this step (>= 0).
        """
        peak = np.minimum(sub.ratio_act.max(-1), EFFORT_RATIO_CAP)
        crossing = sub.crossing.any(-1)
        kmin = np.where(crossing, 0.0, sub.kappa.min(-1))
        stroke_use = np.abs(sub.zeta).max(axis=(1, 2)) / self.params.zeta_max
        speed_use = np.maximum(np.abs(sub.zetadot).max(axis=(1, 2)) / self.vmax,
                               np.nan_to_num(sub.theta_ratio, nan=1.0).max(axis=(1, 2)))
        dv = (ramp.v1 - ramp.v0) / self.vmax
        values = _reward.reward_terms(self.sc, kmin, peak, stroke_use, speed_use, (dv * dv).mean(-1),
                                      terminated.astype(float), kmin_drop, self.margin.min(-1))
        out = dict(zip(_reward.REWARD_OUTPUTS, values))
        out.update({"peak_effort_ratio": peak, "min_rigidity": kmin, "singularity_crossed": crossing})
        return out

    # ----------------------------------------------------------------- state
    _STATE = ("zeta", "zd", "step_idx", "X0", "dX", "T", "kappa", "det", "margin", "ratio", "L0",
              "clipped_total", "s_peak", "s_kmin", "s_ksum", "s_count", "s_stroke", "s_speed", "s_cross",
              "s_reach", "zeta_hist", "v_hist")

    def get_state(self, i: int) -> dict:
        """Copies of env ``i``'s state arrays and its task."""
        state = {name: np.array(getattr(self, name)[i]) for name in self._STATE if getattr(self, name) is not None}
        state["task"] = self.tasks[i]
        return state

    def set_state(self, i: int, state: dict) -> None:
        """Restore env ``i`` from :meth:`get_state`."""
        missing = [k for k in self._STATE if getattr(self, k) is not None and k not in state]
        if missing or "task" not in state:
            raise InvalidInputError(f"state: missing entries {missing + ([] if 'task' in state else ['task'])}")
        if self.record:
            self._grow_history(state["zeta_hist"].shape[0] - 2)
        for name in self._STATE:
            arr = getattr(self, name)
            if arr is None:
                continue
            if name in ("zeta_hist", "v_hist"):
                arr[i] = 0.0
                arr[i, : state[name].shape[0]] = state[name]
            else:
                arr[i] = state[name]
        self.tasks[i] = state["task"]
