"""The parts of the verified fallback (:mod:`baselines.verified_fallback`): settings, plans, the folder.

:class:`FallbackConfig` (the settings, saved in a folder's ``meta.json`` under ``"fallback"``),
:class:`Plan` (a rollout of env actions in the model and what the env did with them),
:func:`action_for_acceleration` (the ``action_mode="acceleration"`` action selecting a given
acceleration) and :func:`save_fallback_policy` (a folder with ``"kind": "verified_fallback"``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pkm_env.errors import InvalidInputError
from planners import PLANNERS

from .policy_folder import write_filter_folder

__all__ = ["FallbackConfig", "Plan", "EnvMismatchError", "action_for_acceleration", "save_fallback_policy",
           "FALLBACK_KIND", "FALLBACK_PREFIX"]

#: ``meta.json`` ``kind`` of a verified-fallback folder
FALLBACK_KIND = "verified_fallback"
#: policy spec prefix: ``fallback:FOLDER`` is the policy folder FOLDER behind the verified fallback
FALLBACK_PREFIX = "fallback:"


class EnvMismatchError(RuntimeError):
    """The env's observation differs from the model's prediction (other env settings, noise, disturbance)."""


@dataclass(frozen=True)
class FallbackConfig:
    """Settings of :class:`~baselines.verified_fallback.VerifiedFallback`.

    Attributes
    ----------
    planners : tuple of str
        Planners tried in order for the first plan when the network's is not accepted (names of
        :data:`planners.PLANNERS`; empty: none).
    planner_options : dict
        ``{planner name: {option: value}}`` passed to :func:`planners.plan`. Default: ``optimal`` without its
        own ``ddp-effort`` fallback solve (``ddp-effort`` has been tried before it).
    accept_fraction : float
        The network's first rollout is accepted without planning if it verifies and its minimum
        kappa_inv >= ``accept_fraction * task.branch_bound`` (>= 0; 0 accepts any verified rollout, a large
        value always plans).
    propose_every : int
        Steps between the network's proposals while it is not the current plan's author (>= 1).
    effort_margin : float
        Largest peak effort ratio a verified plan may have (in (0, 1]; below 1 by round-off only: the
        1 ms record the evaluation scores is rebuilt from the steps and agrees to ~1e-12).

    """

    planners: tuple = ("ddp-effort", "optimal")
    planner_options: dict = field(default_factory=lambda: {"optimal": {"fallback": False}})
    accept_fraction: float = 0.9
    propose_every: int = 10
    effort_margin: float = 1.0 - 1e-6

    def __post_init__(self):
        names = (self.planners,) if isinstance(self.planners, str) else tuple(self.planners)
        object.__setattr__(self, "planners", names)
        unknown = [n for n in names if n not in PLANNERS]
        if unknown:
            raise InvalidInputError(f"FallbackConfig.planners: unknown planner(s) {unknown}; valid: "
                                    f"{', '.join(PLANNERS)}")
        opts = self.planner_options
        if not (isinstance(opts, dict) and all(isinstance(v, dict) for v in opts.values())):
            raise InvalidInputError(f"FallbackConfig.planner_options must map planner names to option dicts, "
                                    f"got {opts!r}")
        if not (isinstance(self.accept_fraction, (int, float)) and self.accept_fraction >= 0):
            raise InvalidInputError(f"FallbackConfig.accept_fraction must be a number >= 0, got "
                                    f"{self.accept_fraction!r}")
        if isinstance(self.propose_every, bool) or not isinstance(self.propose_every, int) or self.propose_every < 1:
            raise InvalidInputError(f"FallbackConfig.propose_every must be an integer >= 1, got {self.propose_every!r}")
        if not (isinstance(self.effort_margin, (int, float)) and 0 < self.effort_margin <= 1):
            raise InvalidInputError(f"FallbackConfig.effort_margin must be in (0, 1], got {self.effort_margin!r}")

    def as_dict(self) -> dict:
        """The settings as JSON-friendly values (for ``meta.json``)."""
        d = asdict(self)
        d["planners"] = list(self.planners)
        return d


@dataclass(eq=False)
class Plan:
    """A rollout in the model: env actions from step ``k0`` on and what the env did with them.

    Attributes
    ----------
    source : str
        ``"network"`` or ``"planner:NAME"``.
    k0 : int
        The step of its first action.
    actions : (H, 3) float32 ndarray
        The env actions of steps ``k0 .. k0 + H - 1``.
    observations : (H + 1, D) float32 ndarray
        The env's observation before each action and after the last.
    step_min_rigidity : (H,) ndarray
        The env's ``info["min_rigidity"]`` of each step (0 at a det(A_hat) sign change).
    complete : bool
        The rollout reached the end of the path (it stops early once it cannot be accepted).
    verified : bool
        Complete, not terminated and within every limit (see the module docstring).
    scores : dict
        The env's running SPEC scores of the rollout's steps (``info["episode_scores"]``; {} if incomplete).

    """

    source: str
    k0: int
    actions: np.ndarray
    observations: np.ndarray
    step_min_rigidity: np.ndarray
    complete: bool
    verified: bool
    scores: dict = field(default_factory=dict)

    def __post_init__(self):
        r = np.asarray(self.step_min_rigidity, float)
        self._suffix_min = np.minimum.accumulate(r[::-1])[::-1] if r.size else r

    @property
    def end(self) -> int:
        """The step after its last action."""
        return self.k0 + len(self.actions)

    def remainder_min_rigidity(self, k: int) -> float:
        """Min of ``step_min_rigidity`` over steps ``k ..`` (inf past its end)."""
        i = k - self.k0
        return float(self._suffix_min[i]) if 0 <= i < len(self._suffix_min) else math.inf

    @property
    def violation(self) -> tuple:
        """A rank of unverified plans, smaller is better: (incomplete, infeasible, peak effort ratio)."""
        peak = float(self.scores.get("peak_effort_ratio", math.inf)) if self.scores else math.inf
        return (not self.complete, not self.scores.get("feasible", False), peak)


def action_for_acceleration(acc, lo, hi) -> np.ndarray:
    """The ``action_mode="acceleration"`` action in [-1, 1] that selects ``acc`` inside ``[lo, hi]``.

    The inverse of :func:`pkm_env.envs.action_modes.map_action` (pivot ``clip(0, lo, hi)``, linear on each
    side); an ``acc`` outside the interval gives the nearest bound's action. acc, lo, hi : (..., 3) [m/s^2].
    """
    acc, lo, hi = (np.asarray(a, dtype=float) for a in (acc, lo, hi))
    pivot = np.clip(0.0, lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(hi > pivot, (acc - pivot) / (hi - pivot), 0.0)
        down = np.where(pivot > lo, (acc - pivot) / (pivot - lo), 0.0)
    return np.clip(np.where(acc >= pivot, up, down), -1.0, 1.0)



def save_fallback_policy(base, out, *, config: FallbackConfig | dict | None = None, name: str | None = None,
                         command: str = "") -> Path:
    """Write a verified-fallback folder ``out``: a ``meta.json`` naming the policy folder ``base`` and the settings.

    As :func:`baselines.shield.save_shielded_policy`: the base files are not copied, ``base_policy`` is its
    path relative to ``out`` and ``meta.json`` has ``"kind": "verified_fallback"`` and ``"fallback"`` (the
    :class:`FallbackConfig` fields), written by :func:`baselines.policy_folder.write_filter_folder`; either
    action mode. ``out`` must exist. Returns ``out``.
    """
    cfg = config if isinstance(config, FallbackConfig) else FallbackConfig(**(config or {}))
    return write_filter_folder(base, out, kind="fallback", settings=cfg.as_dict(), name=name, command=command,
                               extra={"kind": FALLBACK_KIND})
