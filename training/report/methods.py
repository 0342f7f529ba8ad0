"""The methods the report compares, behind one interface: ``method.run(robot, task) -> Motion``.

Three kinds:

- ``planner``: every name in :data:`planners.PLANNERS` (``truncated``, ``ikr``, ``ddp``, ``ddp-effort``,
  ``optimal``, ``mpc``; the last two need casadi and are reported unavailable without it),
  run through :func:`planners.plan`; its compute cost is the planning wall time.
- ``policy``: every shipped policy, i.e. every folder ``training/zoo/<name>/`` holding a ``meta.json``
  (and the ``policy.zip`` it describes, or the base policy a filter folder names), loaded with
  :func:`baselines.policies.load_policy` and rolled out in the environment; its compute cost per task is
  the wall time of all its ``predict`` calls plus ``reset(task)`` (the unit of planning time). Its group
  (a network alone, a model-based filter alone, a network behind a filter) comes from the folder's
  ``meta.json`` (:mod:`training.report.groups`), and a filtered policy's record carries its override rate.
- ``reference``: ``fixed`` holds zeta at the task's ``start_zeta`` (no redundancy resolution at all).

Planners or policies that cannot be imported or loaded are reported as unavailable, never silently
dropped (see :func:`available_methods`).
"""

from __future__ import annotations

import inspect
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import planners
from baselines.policies import load_policy
from pkm_env.errors import InvalidInputError

from .. import ZOO_DIR
from .groups import filter_name, policy_group, policy_label
from .rollout import rollout_policy

__all__ = ["Motion", "Method", "PlannerMethod", "PolicyMethod", "FixedMethod", "available_methods",
           "ZOO_DIR", "zoo_folders", "PLANNER_LABELS"]

#: the folder of shipped policies (one sub-folder per policy)
#: display names of the planners (the paper's names)
PLANNER_LABELS = {"truncated": "truncated (SQP)", "ikr": "IKR (high gain)", "ddp": "global (DDP)",
                  "ddp-effort": "global (DDP + effort limits)", "optimal": "max-min rigidity (hard limits)",
                  "mpc": "max-min rigidity, re-planned (MPC)"}


@dataclass(frozen=True, eq=False)
class Motion:
    """A motion of the redundant joints along a task, and what it cost to compute.

    t : (N,) [s] from 0 to the task's duration at <= 1 ms; zeta, zetadot, zetaddot : (N, 3) [m, m/s, m/s^2].
    compute_time_s : [s] per task: planning wall time (planners), or all ``predict`` calls plus
    ``reset(task)`` (policies).
    reference : ``(t (M,), zeta (M, 3))`` of the IKR reference a global optimisation tracked, or None.
    """

    method: str
    t: np.ndarray
    zeta: np.ndarray
    zetadot: np.ndarray
    zetaddot: np.ndarray
    compute_time_s: float
    compute_kind: str
    success: bool = True
    message: str = ""
    nit: int = 0
    diagnostics: dict = field(default_factory=dict)
    reference: tuple | None = None
    settings: dict = field(default_factory=dict)
    reference_source: str = ""


class Method:
    """Base class: ``name`` (key), ``label`` (display), ``kind`` (planner, policy or reference), ``group``.

    ``group`` is one of :data:`training.report.groups.GROUPS` (the table a method's rows go to).
    """

    name: str = ""
    label: str = ""
    kind: str = ""
    group: str = ""
    filter: str = ""

    def run(self, robot, task, shared=None) -> Motion:  # pragma: no cover - interface
        """Plan or roll out the motion of the redundant joints along ``task``.

        ``shared`` is a dict the methods run on the same task can use to pass results on (the IKR plan
        that the global optimisation tracks).
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _find_reference(diagnostics: dict, t):
    """The IKR reference zeta (M, 3) in a planner's diagnostics, under any of the usual names."""
    for key in ("reference_zeta", "zeta_reference", "zeta_ref", "reference", "ref_zeta"):
        ref = diagnostics.get(key)
        if ref is None:
            continue
        ref = np.asarray(ref, dtype=float)
        if ref.ndim == 2 and ref.shape[1] == 3:
            t_ref = diagnostics.get("reference_t", diagnostics.get("t_reference"))
            t_ref = np.asarray(t_ref, float) if t_ref is not None else np.linspace(t[0], t[-1], len(ref))
            return t_ref, ref
    return None


class PlannerMethod(Method):
    """A planner of :data:`planners.PLANNERS`, with optional keyword options."""

    kind = "planner"
    group = "planner"

    def __init__(self, name: str, **options):
        self.name = name
        self.label = PLANNER_LABELS.get(name, name)
        self.options = options

    def _shared_reference(self, shared):
        """The IKR plan of this task's ``ikr`` run, if this planner tracks an IKR reference of the same gain."""
        if not shared or "ikr" not in shared or "reference" in self.options:
            return None
        params = inspect.signature(planners.get_planner(self.name)).parameters
        if "reference" not in params or "ikr_gain" not in params:
            return None
        gain = self.options.get("ikr_gain", params["ikr_gain"].default)
        ikr = shared["ikr"]
        return ikr if ikr.settings.get("gain") == gain else None

    def run(self, robot, task, shared=None) -> Motion:
        """Plan with :func:`planners.plan`; the compute cost is its ``planning_time_s``.

        The motion is the plan's ``native`` one where the planner has its own (the paper's methods: what the
        paper's findings are about; the high-gain IKR's is above the speed limit, which the env's commands
        cannot exceed), else the motion the env executes with its actions (``optimal``, ``mpc``).

        A global optimisation whose IKR reference (same gain) was already planned on this task gets it
        through the planner's ``reference`` option (the planners are deterministic, so the plan is the
        same); the reference's planning time is then added to its own, so the time is what it would be
        alone.
        """
        ikr = self._shared_reference(shared)
        options = dict(self.options)
        extra_time, note = 0.0, ""
        if ikr is not None:                # the IKR's own motion (its PlanResult's native), as the planner's own
            own = ikr.native
            options["reference"] = {"t": own.t, "zeta": own.zeta, "zetadot": own.zetadot, "zetaddot": own.zetaddot,
                                    "planning_time_s": ikr.planning_time_s}
            extra_time, note = float(ikr.planning_time_s), " (IKR reference from the ikr run, its time added)"
        res = planners.plan(self.name, robot, task, **options)
        if self.name == "ikr" and shared is not None:
            shared["ikr"] = res
        ref = _find_reference(res.diagnostics, res.t)
        source = "its reference as stored by the planner" if ref is not None else ""
        if ref is None and ikr is not None:
            ref = (np.asarray(ikr.native.t), np.asarray(ikr.native.zeta))
            source = "the high-gain IKR plan (`ikr`, same gain) it tracked"
        motion = res if res.native is None else res.native      # the paper's methods: their own motion
        if res.native is not None:
            note += (" (the planner's own motion, as the paper judges it; the env executes its actions within "
                     "the speed limit)")
        return Motion(self.name, np.asarray(motion.t), np.asarray(motion.zeta), np.asarray(motion.zetadot),
                      np.asarray(motion.zetaddot), float(res.planning_time_s) + extra_time, "planning",
                      bool(res.success), str(res.message) + note, int(res.nit), dict(res.diagnostics), ref,
                      dict(res.settings), source)


class FixedMethod(Method):
    """Reference: zeta held at ``task.start_zeta`` for the whole task (a 3RRR with the guides locked)."""

    name = "fixed"
    label = "fixed zeta (reference)"
    kind = "reference"
    group = "reference"

    def run(self, robot, task, shared=None) -> Motion:
        """The constant motion; no compute cost."""
        t = task.sample_times()
        zeta = np.repeat(np.asarray(task.start_zeta, float)[None], t.size, axis=0)
        zero = np.zeros_like(zeta)
        return Motion(self.name, t, zeta, zero, zero.copy(), 0.0, "planning", True, "constant", 0)


class PolicyMethod(Method):
    """A shipped policy, rolled out deterministically in the environment.

    The rollout uses :func:`training.report.rollout.rollout_policy` (which reads the motion the env
    recorded at 1 ms); the compute cost per task is the wall time of all ``policy.predict`` calls plus
    ``policy.reset(task)``. ``group``, ``filter`` and ``label`` come from the folder's ``meta.json``
    (:func:`training.report.groups.policy_group`), read when the method is made (or, for a policy held
    in memory, from its ``meta`` when loaded).
    """

    kind = "policy"

    def __init__(self, folder):
        self.folder = Path(folder)
        self.name = f"policy:{self.folder.name}"
        self._policy = None
        meta = {}
        try:
            meta = json.loads((self.folder / "meta.json").read_text())
        except (OSError, ValueError):
            pass                          # a missing or broken meta.json: load() reports it
        self._set_meta(meta if isinstance(meta, dict) else {})

    def _set_meta(self, meta: dict) -> None:
        try:
            self.group = policy_group(meta)
        except ValueError:
            self.group = "learned"        # load() raises the same error through the loader's checks
        self.filter = filter_name(meta)
        self.label = policy_label(self.folder.name, meta)

    @classmethod
    def from_policy(cls, policy, name: str):
        """A method around an already loaded policy object (``predict``, optional ``reset``, ``meta``)."""
        m = cls(Path(name))
        m._policy = policy
        m._set_meta(getattr(policy, "meta", {}) or {})
        return m

    def load(self):
        """Load (once) and return the policy; raises the loader's error if the folder is broken.

        Raises ValueError if ``meta.json`` names a ``group`` that is not a policy group.
        """
        if self._policy is None:
            self._policy = load_policy(self.folder)
            meta = getattr(self._policy, "meta", {}) or {}
            policy_group(meta)            # an invalid explicit group is an error, not a silent default
            self._set_meta(meta)
        return self._policy

    def run(self, robot, task, shared=None) -> Motion:
        """Roll the policy out on ``task``; see :mod:`training.report.rollout`."""
        policy = self.load()
        meta = getattr(policy, "meta", {}) or {}
        r = rollout_policy(policy, robot, task, meta)
        return Motion(self.name, r.t, r.zeta, r.zetadot, r.zetaddot, r.compute_time_s,
                      "inference per task (predict + reset)", True, f"{r.steps} control steps", r.steps,
                      {"env_scores": r.env_scores, "filter_overrides": r.filter_overrides,
                       "override_rate": r.override_rate})


def zoo_folders(zoo_dir=None) -> list[Path]:
    """Sorted policy folders under ``zoo_dir`` (default :data:`ZOO_DIR`): those with a ``meta.json``."""
    root = Path(zoo_dir) if zoo_dir is not None else ZOO_DIR
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir() if p.is_dir() and (p / "meta.json").is_file())


def available_methods(names=None, *, zoo_dir=None, include_fixed: bool = True):
    """The methods to compare, and the ones that are unavailable with the reason.

    Parameters
    ----------
    names : sequence of str or Method, optional
        Restrict to these method names (planner names, ``fixed``, ``policy:<folder>``); default all.
        :class:`Method` instances are used as they are.
    zoo_dir : path, optional
        Folder of shipped policies (default ``training/zoo``).
    include_fixed : bool
        Add the ``fixed`` reference.

    Returns
    -------
    methods : list of Method
    unavailable : list of (name, reason)

    """
    methods, unavailable = [], []
    if names is not None:
        given = [n for n in names if isinstance(n, Method)]
        names = [n for n in names if not isinstance(n, Method)]
        methods += given
        if not names:
            return methods, unavailable
    try:
        planner_names = list(planners.PLANNERS)
    except ImportError as exc:
        planner_names = []
        unavailable.append(("planners", f"{type(exc).__name__}: {exc}"))
    for name in planner_names:
        if names is not None and name not in names:
            continue
        try:
            planners.get_planner(name)
        except (ImportError, AttributeError) as exc:
            unavailable.append((name, f"{type(exc).__name__}: {exc}"))
            continue
        methods.append(PlannerMethod(name))
    for folder in zoo_folders(zoo_dir):
        m = PolicyMethod(folder)
        if names is not None and m.name not in names:
            continue
        try:
            m.load()
        except (ImportError, ValueError, OSError) as exc:
            unavailable.append((m.name, f"{type(exc).__name__}: {exc}"))
            continue
        methods.append(m)
    if include_fixed and (names is None or "fixed" in names):
        methods.append(FixedMethod())
    if names is not None:
        known = {m.name for m in methods} | {u[0] for u in unavailable}
        unknown = [n for n in names if n not in known]
        if unknown:
            valid = planner_names + ["fixed"] + [f"policy:{p.name}" for p in zoo_folders(zoo_dir)]
            raise InvalidInputError(f"methods: unknown {', '.join(map(repr, unknown))}; valid: {', '.join(valid)}")
    return methods, unavailable


def timed(fn, *args, **kwargs):
    """``(result, wall seconds)`` of one call."""
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0
