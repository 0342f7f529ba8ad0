"""A lookahead shield: a policy's command checked against the robot model a short time ahead.

Behaviour-cloned policies fail in a few sharp ways (SPEC section 6): they drive a zeta off its stroke,
reach an unreachable pose, or let the rigidity fall until the robot crosses a type II singularity (where
the efforts grow without bound). :class:`LookaheadShield` wraps any policy with SB3's
``predict(obs, deterministic=True)`` and, at every control step, predicts with the analytic model what
its command does over the next ~0.2 s:

1. the candidate command ``v1`` is reached linearly over the step (the env's ramp, constant zetaddot) and
   then held (constant zetadot); the robot is evaluated at the instants ``horizon_s`` after now:
   reachability, stroke, effort ratios ``|effort| / limit``, rigidity ``kappa_inv`` and the sign of
   ``det(A_hat)`` (a change = a singularity crossing);
2. the policy's command passes unchanged if that prediction is *safe*: every pose reachable, inside the
   stroke, no sign change, peak effort ratio <= ``effort_margin`` and rigidity >= ``rigidity_floor``;
3. otherwise the command is replaced by the best of the candidates ``v0 + accel_step * d`` (``v0`` the
   previous command; ``d`` one of ``directions``: by default the 7 of {-1, 0, 1}^3 with at most one
   non-zero entry, i.e. hold the velocity or change one zeta's by a bounded acceleration) and the
   policy's own command, scored by
   ``min(kappa_min, 1) - effort_weight * max(peak - effort_margin, 0) - dead_weight * unsafe
   - closeness_weight * |v1 - a_policy|_1`` (actions in units of the speed limit).

The shield reads the state from the observation (zeta and zetadot, entries 0-5) and counts steps from
``reset(task)``, so it needs the episode's task (``baselines.rollout.run_episode`` passes it). It is a
model-predictive safety filter, not learned: the learned part is the wrapped policy, and the shield's
compute is counted in the policy's ``predict`` time. Its settings are saved in a policy folder's
``meta.json`` under ``"shield"`` (see :func:`baselines.policies.load_policy`).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pkm_env.envs import numba_available
from pkm_env.evaluator import evaluate, quintic_path, robot_constants
from pkm_env.params import RobotParams

from .policy_folder import write_filter_folder

try:  # the compiled filter (extra "fast"); PKM_ENV_BACKEND=numpy forces numpy here as in the env
    if not numba_available():
        raise ImportError
    from . import _shield_nb as _nb
except ImportError:
    _nb = None

__all__ = ["ShieldConfig", "LookaheadShield", "HoldPolicy", "DIRECTIONS", "save_shielded_policy",
           "SHIELD_FORMAT"]

#: ``meta.json`` ``format`` of a shield folder (the policy folder format of :mod:`baselines.policies`)
SHIELD_FORMAT = "pkm-policy-1"

_GRID = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=3)))
#: directions of the candidate velocity changes: ``grid`` all 27 of {-1, 0, 1}^3, ``axes`` the 7 with at
#: most one non-zero entry (no change, or one zeta sped up or slowed down)
DIRECTIONS = {"grid": _GRID, "axes": np.ascontiguousarray(_GRID[np.abs(_GRID).sum(-1) <= 1])}


@dataclass(frozen=True)
class ShieldConfig:
    """Settings of :class:`LookaheadShield` (all dimensionless unless stated).

    Attributes
    ----------
    rigidity_floor : float
        The prediction is unsafe if kappa_inv falls below this (0..1).
    effort_margin : float
        ... or if an effort ratio exceeds this (< 1 leaves room for what the coarse prediction misses).
    accel_step : float
        Size of the candidate velocity changes per control step, in units of the speed limit (0.05 at
        0.17 m/s and dt = 0.01 s is 0.85 m/s^2, about 370 N on the 433 kg reflected drive mass).
    horizon_s : tuple of float
        [s] instants after now at which the prediction is evaluated (ascending, > 0).
    directions : {"axes", "grid"}
        The candidate velocity changes (7 or 27; see :data:`DIRECTIONS`).
    effort_weight, dead_weight, closeness_weight : float
        Weights of the replacement score (see the module docstring).

    """

    rigidity_floor: float = 0.85
    effort_margin: float = 0.97
    accel_step: float = 0.05
    horizon_s: tuple = (0.005, 0.01, 0.035, 0.06, 0.11, 0.16, 0.21)
    directions: str = "axes"
    effort_weight: float = 10.0
    dead_weight: float = 100.0
    closeness_weight: float = 0.01

    def __post_init__(self):
        h = np.asarray(self.horizon_s, dtype=float)
        checks = {"rigidity_floor": 0.0 <= self.rigidity_floor <= 1.0, "effort_margin": 0.0 < self.effort_margin,
                  "accel_step": 0.0 < self.accel_step <= 2.0,
                  "horizon_s": h.ndim == 1 and h.size >= 1 and bool(np.all(np.isfinite(h)))
                  and bool(np.all(h > 0)) and bool(np.all(np.diff(h) > 0)),
                  "directions": self.directions in DIRECTIONS, "effort_weight": self.effort_weight >= 0,
                  "dead_weight": self.dead_weight >= 0,
                  "closeness_weight": self.closeness_weight >= 0}
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"ShieldConfig: invalid {', '.join(bad)} (rigidity_floor in [0, 1], effort_margin > 0, "
                             "accel_step in (0, 2], horizon_s ascending positive seconds, directions 'axes' or 'grid', "
                             "weights >= 0); got "
                             f"{self}")
        object.__setattr__(self, "horizon_s", tuple(float(x) for x in h))

    def as_dict(self) -> dict:
        """The settings as JSON-friendly values (for ``meta.json``)."""
        d = asdict(self)
        d["horizon_s"] = list(self.horizon_s)
        return d


class HoldPolicy:
    """The shield's ablation base: repeat the previous command (observation entries 3-5), i.e. no zeta acceleration.

    ``LookaheadShield(HoldPolicy())`` is the shield alone, with nothing learned
    (``python -m training.evaluate shield:hold``).
    """

    name = "shield:hold"
    meta: dict = {"algo": "hold", "env_kwargs": {}}

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """``(obs[..., 3:6] as float32, None)``."""
        return np.asarray(obs, np.float32)[..., 3:6].copy(), None


class LookaheadShield:
    """``policy`` with its commands filtered by a short model prediction (see the module docstring).

    Parameters
    ----------
    policy : object with ``predict(obs, deterministic=True) -> (action, state)``; optionally ``reset(task)``
        The wrapped policy; other attributes (``meta``, ``name``, spaces) are read through to it.
    config : ShieldConfig or dict, optional
    robot_params : RobotParams, optional
        The env's robot (default: the prototype).
    dt : float
        [s] the env's control period.

    Attributes
    ----------
    steps, replaced, overridden : int
        Since construction: steps seen, steps where the prediction of the policy's command was unsafe (the
        shield intervened), and steps where the command sent differs from the policy's own (clipped)
        command (``overridden / steps`` is the override rate the report shows; an intervention can keep
        the policy's command when no candidate scores better).

    """

    def __init__(self, policy, config: ShieldConfig | dict | None = None, robot_params: RobotParams | None = None,
                 dt: float = 0.01):
        self.policy = policy
        self.config = config if isinstance(config, ShieldConfig) else ShieldConfig(**(config or {}))
        self.params = robot_params if robot_params is not None else RobotParams()
        self.dt = float(dt)
        self._kc = robot_constants(self.params)
        self._kv = np.array(self._kc)                                    # the compiled kernels' argument
        self._inv_lim = self._kc.inv_effort_limits
        self._s = np.concatenate([[0.0], self.config.horizon_s])       # s = 0: now (the reference det sign)
        self._ramp = self._s <= self.dt + 1e-12
        self.task = None
        self.step_index = 0
        self.steps = self.replaced = self.overridden = 0
        self.backend = "numba" if _nb is not None else "numpy"
        self._dirs = DIRECTIONS[self.config.directions]
        self._horizon = self._s[1:]
        self._zmax, self._vmax = float(self.params.zeta_max), float(self.params.zeta_speed_limit)
        if _nb is not None:
            c = self.config
            self._cfg = np.array([c.rigidity_floor, c.effort_margin, c.accel_step, c.effort_weight, c.dead_weight,
                                  c.closeness_weight])
            self._out = np.empty(3, np.float32)

    def __getattr__(self, name):
        if name == "policy":
            raise AttributeError(name)
        return getattr(self.policy, name)

    def reset(self, task) -> None:
        """Start an episode of ``task`` (a :class:`pkm_env.tasks.Task`) and reset the wrapped policy."""
        self.task = task
        self._X0 = np.asarray(task.X_start, float)
        self._dX = np.asarray(task.X_end, float) - self._X0
        self._T = float(task.duration)
        self.step_index = 0
        if hasattr(self.policy, "reset"):
            self.policy.reset(task)

    def predict_outcome(self, obs, commands):
        """The prediction for candidate commands.

        obs : (D,) the env's observation now; commands : (C, 3) in units of the speed limit.
        Returns ``unsafe (C,) bool, peak (C,) effort ratio, kappa_min (C,)`` over ``horizon_s``
        (``unsafe``: unreachable, off the stroke or a det(A_hat) sign change).
        """
        z0 = np.asarray(obs[0:3], float) * self._zmax
        v0 = np.asarray(obs[3:6], float) * self._vmax
        v1 = np.asarray(commands, float).reshape(-1, 3) * self._vmax     # (C, 3)
        if self.backend == "numba":
            out = np.empty(len(v1), bool), np.empty(len(v1)), np.empty(len(v1))
            _nb.outcome_nb(self._kv, self._X0, self._dX, self._T, self.step_index * self.dt, z0, v0, v1,
                           self._horizon, self.dt, *out)
            return out
        return self._outcome_numpy(z0, v0, v1)

    def _outcome_numpy(self, z0, v0, v1):
        dt = self.dt
        S = self._s[None, :, None]                                       # (1, P, 1)
        acc = ((v1 - v0) / dt)[:, None, :]
        ramp = self._ramp[None, :, None]
        zeta = np.where(ramp, z0 + v0 * S + 0.5 * acc * S * S, z0 + 0.5 * (v0 + v1[:, None]) * dt
                        + v1[:, None] * (S - dt))
        zd = np.where(ramp, v0 + acc * S, v1[:, None] + 0.0 * S)
        zdd = np.where(ramp, acc + 0.0 * S, 0.0)
        t = self.step_index * dt + self._s
        X, Xd, Xdd = quintic_path(self._X0, self._dX, np.asarray(self._T), t)
        X, Xd, Xdd = (np.broadcast_to(a, zeta.shape) for a in (X, Xd, Xdd))
        ev = evaluate(self.params, X, Xd, Xdd, zeta, zd, zdd)
        with np.errstate(invalid="ignore"):
            ratio = np.abs(ev.efforts[:, 1:]) * self._inv_lim
        peak = np.nan_to_num(ratio.max(-1), nan=np.inf).max(-1)
        kappa_min = np.nan_to_num(ev.kappa[:, 1:], nan=0.0).min(-1)
        sign_now = np.sign(ev.det[:, :1])
        unsafe = ((~ev.reachable).any(-1) | (np.abs(zeta) > self._zmax).any((-1, -2))
                  | (np.sign(ev.det[:, 1:]) != sign_now).any(-1))
        return unsafe, peak, kappa_min

    def filter(self, obs, action) -> np.ndarray:
        """The shield's command (3,) float32 for the policy's ``action`` (3,) at observation ``obs``."""
        if self.task is None:
            raise RuntimeError("LookaheadShield.predict before reset(task): the shield needs the episode's task")
        cfg = self.config
        if self.backend == "numba":
            replaced = _nb.filter_nb(self._kv, self._X0, self._dX, self._T, self.step_index * self.dt, obs,
                                     np.asarray(action, np.float32).reshape(3), self._horizon, self.dt, self._zmax,
                                     self._vmax, self._dirs, self._cfg, self._out)
            self.replaced += int(replaced)
            return self._out.copy()
        a0 = np.clip(np.asarray(action, float).reshape(3), -1.0, 1.0)
        unsafe, peak, kmin = self.predict_outcome(obs, a0[None])
        if not (unsafe[0] or peak[0] > cfg.effort_margin or kmin[0] < cfg.rigidity_floor):
            return a0.astype(np.float32)
        self.replaced += 1
        v0 = np.asarray(obs[3:6], float)
        cands = np.clip(np.concatenate([a0[None], v0 + cfg.accel_step * self._dirs]), -1.0, 1.0)
        unsafe, peak, kmin = self.predict_outcome(obs, cands)
        score = (np.minimum(kmin, 1.0) - cfg.effort_weight * np.maximum(peak - cfg.effort_margin, 0.0)
                 - cfg.dead_weight * unsafe - cfg.closeness_weight * np.abs(cands - a0).sum(-1))
        return cands[int(np.argmax(score))].astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style ``(action (3,) float32, None)`` for one raw observation ``obs`` (D,)."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 1:
            raise ValueError(f"LookaheadShield.predict: one observation (D,) at a time, got shape {obs.shape}")
        action, _ = self.policy.predict(obs, deterministic=True)
        return self.advance(obs, action)[0], None

    def advance(self, obs, action) -> tuple[np.ndarray, bool]:
        """Filter ``action`` at ``obs`` (:meth:`filter`) and move on one step: ``(command (3,) float32, replaced)``."""
        before = self.replaced
        out = self.filter(obs, action)
        self.step_index += 1
        self.steps += 1
        if np.any(out != np.clip(np.asarray(action, np.float32).reshape(3), -1.0, 1.0)):
            self.overridden += 1
        return out, self.replaced > before

    def __repr__(self) -> str:
        return f"LookaheadShield({self.policy!r}, {self.config})"


def save_shielded_policy(base, out, *, config: ShieldConfig | dict | None = None, name: str | None = None,
                         command: str = "") -> Path:
    """Write a shield folder ``out``: a ``meta.json`` naming the policy folder ``base`` and the shield settings.

    The base policy's files are not copied: ``base_policy`` holds its path relative to ``out`` (so a zoo
    entry can shield a sibling). ``out`` must exist and be empty or hold only a previous shield folder's
    files (see :func:`baselines.policies.prepare_output_dir`). The shield predicts velocity commands, so a
    base trained with ``action_mode="acceleration"`` is refused (``CheckpointError``; the verified fallback
    takes either mode). Written by :func:`baselines.policy_folder.write_filter_folder`. Returns ``out``.
    """
    cfg = config if isinstance(config, ShieldConfig) else ShieldConfig(**(config or {}))
    return write_filter_folder(base, out, kind="shield", settings=cfg.as_dict(), name=name, command=command,
                               action_modes=("velocity",))
