"""The paper's three findings, judged from the scores of the benchmark tasks.

The paper (section 5 and the conclusions) reports:

1. **truncated** optimisation: feasible efforts, but it loses rigidity near the singularity and fails
   under the -0.3 N m disturbance;
2. high-gain **IKR**: keeps rigidity (and precision under the disturbance), but its prismatic actuators
   demand forces beyond their limit (~1000 N against 500 N);
3. **global** optimisation (DDP on the IKR reference): keeps both, rigid and within the limits.

Each finding is a conjunction of tests on the score dictionaries; the thresholds are fixed here, stated
in the report, and never tuned per run.
"""

from __future__ import annotations

import math

__all__ = ["RIGID_MIN", "PRECISE_MM", "PRECISE_DEG", "judge_findings", "Finding", "why_infeasible"]

#: min kappa_inv along the motion at or above which a plan "keeps rigidity"
RIGID_MIN = 0.2
#: a plan "succeeds under the disturbance" when the simulation does not reach a singularity (finite errors)
#: and its final error is at or below these [mm], [deg]
PRECISE_MM = 5.0
PRECISE_DEG = 5.0


class Finding:
    """One finding: ``title``, ``claim`` (the paper's words), per-task ``checks`` and the verdict."""

    def __init__(self, title: str, claim: str, method: str):
        self.title, self.claim, self.method = title, claim, method
        self.per_task: dict[str, tuple[bool | None, str]] = {}
        #: (tasks where the statement holds, tasks) on the held-out suite, or None
        self.heldout: tuple[int, int] | None = None

    @property
    def verdict(self) -> str:
        """``reproduces``, ``partly reproduces``, ``does not reproduce`` or ``not tested``."""
        vals = [v for v, _ in self.per_task.values() if v is not None]
        if not vals:
            return "not tested"
        if all(vals):
            return "reproduces"
        return "partly reproduces" if any(vals) else "does not reproduce"

    def sentence(self) -> str:
        """One sentence: verdict, then the numbers per task."""
        parts = [f"{task}: {why}" for task, (_, why) in self.per_task.items()]
        if not parts:
            return f"**{self.title}** ({self.claim}): **{self.verdict}**: no result for method `{self.method}`."
        detail = "; ".join(parts)
        extra = ""
        if self.heldout is not None:
            extra = f" On the held-out random tasks the same statement holds on {self.heldout[0]} of {self.heldout[1]}."
        return f"**{self.title}** ({self.claim}): **{self.verdict}**. {detail}.{extra}"


def why_infeasible(s: dict) -> str:
    """The violated parts of ``feasible`` (SPEC section 6), e.g. ``"speed limit, effort 1.3 x limit"``."""
    out = []
    if not math.isfinite(s["peak_effort_ratio"]):
        out.append("leaves the reachable set or meets a singularity")
    elif s["peak_effort_ratio"] > 1.0:
        out.append(f"effort {s['peak_effort_ratio']:.3g} x limit")
    if not s.get("speed_ok", True):
        out.append("speed limit exceeded")
    if not s.get("stroke_ok", True):
        out.append("stroke exceeded")
    if s.get("singularity_crossing", False):
        out.append("crosses a singularity")
    return ", ".join(out) if out else "feasible"


def _feas(s: dict) -> str:
    if s["feasible"]:
        return f"feasible (peak effort {s['peak_effort_ratio']:.3g} x limit)"
    return f"infeasible: {why_infeasible(s)}"


def _precise(s: dict) -> bool | None:
    """True/False: succeeds under the disturbance; None: not simulated."""
    mm, deg = s.get("disturbed_final_error_mm", math.nan), s.get("disturbed_final_error_deg", math.nan)
    if math.isnan(mm) or math.isnan(deg):
        return None
    return mm <= PRECISE_MM and deg <= PRECISE_DEG     # inf (lost at a singularity) fails


def _err(s: dict) -> str:
    mm, deg = s.get("disturbed_final_error_mm", math.nan), s.get("disturbed_final_error_deg", math.nan)
    if math.isnan(mm):
        return "no disturbed simulation"
    if math.isinf(mm):
        return "lost under the disturbance (the simulation reached a singularity or left the reachable set)"
    return f"final error under the disturbance {mm:.3g} mm / {deg:.3g} deg"


def _check_truncated(s: dict):
    within = s["peak_effort_ratio"] <= 1.0
    soft = s["min_rigidity"] < RIGID_MIN
    prec = _precise(s)
    ok = (within and soft and prec is False) if prec is not None else (None if within and soft else False)
    return ok, f"{_feas(s)}, min rigidity {s['min_rigidity']:.3g}, {_err(s)}"


def _check_ikr(s: dict):
    ok = s["min_rigidity"] >= RIGID_MIN and s["peak_zeta_force_ratio"] > 1.0 and _precise(s) is not False
    return ok, (f"min rigidity {s['min_rigidity']:.3g}, peak zeta force {s['peak_zeta_force_ratio']:.3g} x its "
                f"limit, {_err(s)}")


def _check_global(s: dict):
    ok = s["min_rigidity"] >= RIGID_MIN and bool(s["feasible"]) and _precise(s) is not False
    return ok, f"{_feas(s)}, min rigidity {s['min_rigidity']:.3g}, {_err(s)}"


def judge_findings(results: dict) -> list[Finding]:
    """Judge the three findings (plus the ``ddp-effort`` variant when it ran).

    results : dict ``(method, task_id) -> record`` where a record holds the score keys of
    :data:`pkm_env.scores.SCORE_KEYS` plus ``peak_zeta_force_ratio`` (max over time of ``|F_i| / 500 N``).
    The verdict comes from the benchmark tasks; records of ``random`` tasks (key ``(method, "random", seed)``
    or a list under ``(method, "random")``) only add how often the same statement holds on them.
    """
    specs = [
        (Finding("Truncated optimisation", "feasible efforts, but loses rigidity and fails under the disturbance",
                 "truncated"), _check_truncated),
        (Finding("High-gain inverse kinematic resolution",
                 "keeps rigidity, but exceeds the prismatic actuators' force limit", "ikr"), _check_ikr),
        (Finding("Global optimisation (DDP)", "keeps rigidity and stays within the limits", "ddp"), _check_global),
        (Finding("Global optimisation with the limits as penalties (`ddp-effort`, this project's variant)",
                 "keeps rigidity and stays within the limits", "ddp-effort"), _check_global),
    ]
    tasks = sorted({k[1] for k in results if k[1] in ("rotate-singular", "line-singular")})
    out = []
    for f, check in specs:
        for task in tasks:
            s = results.get((f.method, task))
            if s is not None:
                f.per_task[task] = check(s)
        heldout = results.get((f.method, "random"), [])
        if heldout:
            oks = [check(s)[0] for s in heldout]
            f.heldout = (sum(1 for v in oks if v), len(oks))
        if f.method != "ddp-effort" or f.per_task:
            out.append(f)
    return out
