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

__all__ = ["RIGID_MIN", "PRECISE_MM", "PRECISE_DEG", "judge_findings", "Finding"]

#: min kappa_inv along the motion at or above which a plan "keeps rigidity"
RIGID_MIN = 0.2
#: final disturbed error at or below which a plan "succeeds under the disturbance" [mm], [deg]
PRECISE_MM = 1.0
PRECISE_DEG = 0.5


class Finding:
    """One finding: ``title``, ``claim`` (the paper's words), per-task ``checks`` and the verdict."""

    def __init__(self, title: str, claim: str, method: str):
        self.title, self.claim, self.method = title, claim, method
        self.per_task: dict[str, tuple[bool | None, str]] = {}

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
        detail = "; ".join(parts) if parts else f"no result for method '{self.method}'"
        return f"**{self.title}** ({self.claim}): **{self.verdict}**. {detail}."


def _precise(s: dict) -> bool | None:
    mm, deg = s.get("disturbed_final_error_mm", math.nan), s.get("disturbed_final_error_deg", math.nan)
    if math.isnan(mm) or math.isnan(deg):
        return None
    return mm <= PRECISE_MM and deg <= PRECISE_DEG


def _err(s: dict) -> str:
    mm, deg = s.get("disturbed_final_error_mm", math.nan), s.get("disturbed_final_error_deg", math.nan)
    if math.isnan(mm):
        return "no disturbed simulation"
    return f"final error under the disturbance {mm:.3g} mm / {deg:.3g} deg"


def judge_findings(results: dict) -> list[Finding]:
    """Judge the three findings.

    results : dict ``(method, task_id) -> record`` where a record holds the score keys of
    :data:`pkm_env.scores.SCORE_KEYS` plus ``peak_zeta_force_ratio`` (max over time of ``|F_i| / 500 N``)
    and ``peak_theta_torque_ratio``. Only the benchmark tasks present in ``results`` are judged.
    """
    tasks = sorted({t for (_, t) in results if t in ("rotate-singular", "line-singular")})
    f1 = Finding("Truncated optimisation",
                 "feasible efforts, but loses rigidity and fails under the disturbance", "truncated")
    f2 = Finding("High-gain inverse kinematic resolution",
                 "keeps rigidity, but exceeds the prismatic actuators' force limit", "ikr")
    f3 = Finding("Global optimisation (DDP)", "keeps rigidity and stays within the limits", "ddp")
    for task in tasks:
        s = results.get(("truncated", task))
        if s is not None:
            within = s["peak_effort_ratio"] <= 1.0
            soft = s["min_rigidity"] < RIGID_MIN
            prec = _precise(s)
            ok = within and soft and (prec is False)
            f1.per_task[task] = (ok if prec is not None else (None if within and soft else False),
                                 f"peak effort {s['peak_effort_ratio']:.3g} x limit, min rigidity "
                                 f"{s['min_rigidity']:.3g}, {_err(s)}")
        s = results.get(("ikr", task))
        if s is not None:
            rigid = s["min_rigidity"] >= RIGID_MIN
            over = s["peak_zeta_force_ratio"] > 1.0
            prec = _precise(s)
            ok = rigid and over and prec is not False
            f2.per_task[task] = (ok, f"min rigidity {s['min_rigidity']:.3g}, peak zeta force "
                                     f"{s['peak_zeta_force_ratio']:.3g} x 500 N, {_err(s)}")
        s = results.get(("ddp", task))
        if s is not None:
            rigid = s["min_rigidity"] >= RIGID_MIN
            prec = _precise(s)
            ok = rigid and bool(s["feasible"]) and prec is not False
            f3.per_task[task] = (ok, f"feasible {'yes' if s['feasible'] else 'no'} (peak effort "
                                     f"{s['peak_effort_ratio']:.3g} x limit), min rigidity "
                                     f"{s['min_rigidity']:.3g}, {_err(s)}")
    return [f1, f2, f3]
