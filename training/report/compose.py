"""Figures and text of the report: turns the scored entries into PNGs, ``report.md`` and ``report.html``."""

from __future__ import annotations

import math
import os
import time

import numpy as np

import planners
from pkm_env.dynamics import THETA_IDX, X_IDX, ZETA_IDX
from pkm_env.scores import SCORE_KEYS

from . import figures as F
from .document import Bullets, Figure, Heading, Paragraph, Table, fmt, fmt_share, to_html, to_markdown
from .findings import PRECISE_DEG, PRECISE_MM, RIGID_MIN, judge_findings
from .groups import FILTERED_GROUPS, GROUP_TITLES, GROUPS, method_group
from .keys import BENCHMARK_TASKS, EXTRA_KEYS

__all__ = ["write_documents", "SUMMARY_COLUMNS", "OVERRIDE_COLUMN", "TIME_COLUMN", "summary_rows",
           "summary_header", "summary_tables", "summary_blocks", "groups_present"]

#: (record key, column title) of the summary table, one row per method and benchmark task
SUMMARY_COLUMNS = (("feasible", "feasible"), ("peak_effort_ratio", "peak effort / limit"),
                   ("peak_zeta_force_N", "peak zeta force [N]"), ("min_rigidity", "min rigidity"),
                   ("mean_rigidity", "mean rigidity"), ("disturbed_final_error_mm", "disturbed final error [mm]"),
                   ("disturbed_final_error_deg", "disturbed final error [deg]"),
                   ("compute_time_s", "time per task [s]"))
#: the title of the time column (the only column that varies between runs)
TIME_COLUMN = dict(SUMMARY_COLUMNS)["compute_time_s"]
#: the extra column of the filtered groups' tables (share of steps where the filter replaced the command)
OVERRIDE_COLUMN = "override rate"
_HELDOUT_MEDIANS = ("peak_effort_ratio", "min_rigidity", "disturbed_final_error_mm", "disturbed_final_error_deg")


def groups_present(methods) -> list[str]:
    """The groups of ``methods`` (:data:`training.report.groups.GROUPS` order), each once."""
    have = {method_group(m) for m in methods}
    return [g for g in GROUPS if g in have]


def summary_header(group: str) -> tuple:
    """Column titles of the summary table of ``group`` (filtered groups add the override rate)."""
    extra = (OVERRIDE_COLUMN,) if group in FILTERED_GROUPS else ()
    return ("task", "method") + extra + tuple(c for _, c in SUMMARY_COLUMNS)


def summary_rows(entries, task_ids, group: str | None = None) -> tuple:
    """Rows ``(task, method label, [override rate,] formatted cells...)`` of the summary table.

    ``group``: only the methods of that group (and the override rate for a filtered group); None: all
    methods, no override column.
    """
    rows = []
    for tid in task_ids:
        for e in entries:
            if e.task.task_id != tid or (group is not None and method_group(e.method) != group):
                continue
            extra = (fmt_share(e.record.get("override_rate")),) if group in FILTERED_GROUPS else ()
            rows.append((tid, e.method.label) + extra + tuple(fmt(e.record[k]) for k, _ in SUMMARY_COLUMNS))
    return tuple(rows)


def summary_tables(entries, task_ids) -> list:
    """``[(group, Table), ...]``: the summary table split into the groups present, in :data:`GROUPS` order."""
    out = []
    for g in groups_present([e.method for e in entries]):
        rows = summary_rows(entries, task_ids, g)
        if rows:
            out.append((g, Table(summary_header(g), rows)))
    return out


def summary_blocks(entries, task_ids) -> list:
    """The summary as document blocks: per group a bold title paragraph and its table."""
    blocks = []
    for g, table in summary_tables(entries, task_ids):
        blocks += [Paragraph(f"**{GROUP_TITLES[g]}**"), table]
    return blocks


_GROUP_NOTE = ("Rows are in separately labelled groups: **planners**; **learned** (a network alone: nothing but "
               "the trained network runs); **model-based filter alone** (a filter around a policy with nothing "
               "learned, e.g. the lookahead shield around 'hold the previous command'); **learned + filter** "
               "(a network behind a model-based filter: the lookahead shield or a verified fallback); the "
               "**reference**. A policy's group comes from its folder's `meta.json` "
               "(`training/report/groups.py`). The **override rate** of a filtered row is the share of control "
               "steps where the filter's command differed from its base policy's. **time per task** is the "
               "planning wall time for a planner, and for a policy the wall time of all its `predict` calls "
               "plus `reset` over the episode: the same unit, seconds per task.")


def _full_table(entries, tid) -> Table:
    es = [e for e in entries if e.task.task_id == tid]
    keys = SCORE_KEYS + EXTRA_KEYS + ("compute_time_s", "override_rate", "nit", "success", "message")

    def cell(e, k):
        if k == "message":
            return str(e.record[k])[:100]
        if k == "override_rate":
            return fmt_share(e.record.get(k))
        return fmt(e.record[k])

    rows = ((("group",) + tuple(method_group(e.method) for e in es)),) + tuple(
        (k,) + tuple(cell(e, k) for e in es) for k in keys)
    return Table(("score",) + tuple(e.method.label for e in es), rows,
                 caption=f"Every score on `{tid}` (`pkm_env.scores.score_motion`; compute_time_s = seconds per "
                         "task: planning wall time, or for a policy all `predict` calls plus `reset`; "
                         "override_rate: filtered policies only).")


def _heldout_table(entries, methods) -> Table:
    rows = []
    for m in sorted(methods, key=lambda m: GROUPS.index(method_group(m))):
        recs = [e.record for e in entries if e.method is m and e.task.task_id == "random"]
        if not recs:
            continue
        n = len(recs)
        errors = sum(1 for e in entries if e.method is m and e.task.task_id == "random" and e.error)
        feas = sum(1 for r in recs if r["feasible"] is True)
        lost = sum(1 for r in recs if math.isinf(r["disturbed_final_error_mm"]))
        med = [fmt(float(np.nanmedian([r[k] for r in recs]))) if any(not math.isnan(r[k]) for r in recs)
               else "n/a" for k in _HELDOUT_MEDIANS]
        times = [r["compute_time_s"] for r in recs if not math.isnan(r["compute_time_s"])]
        counted = [r for r in recs if r.get("filter_overrides") is not None]
        steps = sum(int(r["nit"]) for r in counted)
        rate = fmt_share(sum(r["filter_overrides"] for r in counted) / steps) if steps else "n/a"
        rows.append((GROUP_TITLES[method_group(m)].split(" (")[0], m.label, str(n), str(errors), f"{feas}/{n}", *med,
                     str(lost), rate, fmt(float(np.mean(times))) if times else "n/a"))
    return Table(("group", "method", "tasks", "errors", "feasible", "median peak effort / limit",
                  "median min rigidity", "median disturbed final error [mm]", "median disturbed final error [deg]",
                  "lost under disturbance", OVERRIDE_COLUMN, "mean time per task [s]"), tuple(rows),
                 caption="Held-out random tasks (SPEC section 5): counts and medians over the suite, by group; "
                         "override rate: overridden steps / steps over the suite (filtered policies only); "
                         "every per-task number is in `scores.csv` / `scores.json`.")


def _ddp_reference(robot, task, ddp_entry, ikr_entry):
    """``(t, zeta, note)`` of the IKR reference the DDP tracked: stored in its diagnostics, else re-planned.

    The re-plan uses the DDP's own ``ikr_gain`` setting; the ``ikr`` run of the report is reused when its
    gain is the same (the planners are deterministic).
    """
    m = ddp_entry.motion
    if m.reference is not None:
        return m.reference[0], m.reference[1], m.reference_source or "its reference"
    gain = m.settings.get("ikr_gain")
    if ikr_entry is not None and (gain is None or ikr_entry.motion.settings.get("gain") == gain):
        return ikr_entry.motion.t, ikr_entry.motion.zeta, "its reference, the high-gain IKR plan (`ikr`)"
    try:
        opts = {"gain": gain} if gain is not None else {}
        r = planners.plan("ikr", robot, task, **opts)
    except Exception as exc:  # noqa: BLE001 - the figure then shows the DDP alone and says why
        return None, None, f"no reference (re-planning the IKR failed: {type(exc).__name__})"
    return r.t, r.zeta, f"its reference, re-planned with the IKR at the DDP's gain {gain}"


def _task_figures(folder, robot, tid, entries, disturbance: bool):
    """The five figures of one benchmark task; returns ``[(filename, caption), ...]``."""
    es = [e for e in entries if e.task.task_id == tid and e.scores is not None]
    task = next(e.task for e in entries if e.task.task_id == tid)
    by = {e.method.name: e for e in es}
    out = []
    t = task.sample_times()
    X_path = task.pose(t)[0]
    shown = by.get("ddp") or (es[0] if es else None)
    if shown is not None:
        poses = [(f"start ({shown.method.label})", X_path[0], shown.motion.zeta[0]),
                 (f"end ({shown.method.label})", X_path[-1], shown.motion.zeta[-1])]
    else:
        poses = [("start (start_zeta)", X_path[0], task.start_zeta)]
    tr = by.get("truncated")
    res = tr.scores.disturbance_result if tr is not None else None
    traj = getattr(res, "trajectory", None)
    if traj is not None and len(traj.t):
        q = np.asarray(traj.q[-1])
        lost = "" if getattr(res, "completed", True) else ", lost"
        poses.append((f"truncated under {robot.params.disturbance_moment:+.1f} N m, t = {traj.t[-1]:.3g} s{lost}",
                      q[X_IDX], q[ZETA_IDX], q[THETA_IDX]))
    name = f"workspace_{tid}.png"
    F.workspace_figure(folder / name, robot, task, X_path, poses, title=f"Workspace and path: {tid}")
    out.append((name, f"{tid}: guides, the 3RRR's (zeta = 0) singularity locus det(A_hat) = 0 at the path's "
                      "mid orientation, the end-effector path and the robot at its start and end (paper Fig. 3a); "
                      "dashed: the truncated plan's simulated state at the end of its disturbed run (Fig. 3b)."))
    name = f"efforts_{tid}.png"
    F.efforts_figure(folder / name, [(e.method.name, e.method.label, e.scores.t, e.scores.efforts) for e in es],
                     robot.params.effort_limit_array, title=f"Actuator efforts against their limits: {tid}")
    out.append((name, f"{tid}: the six actuator efforts of every method against their limits (dashed), "
                      "paper Fig. 4."))
    if "ddp" in by:
        d = by["ddp"]
        t_ref, z_ref, ref_note = _ddp_reference(robot, task, d, by.get("ikr"))
        others = [(n, by[n].method.label, by[n].motion.t, by[n].motion.zeta) for n in ("ddp-effort",) if n in by]
        name = f"zeta_{tid}.png"
        F.zeta_figure(folder / name, d.motion.t, d.motion.zeta, t_ref, z_ref, others=others,
                      zeta_max=robot.params.zeta_max, title=f"zeta(t) of the global optimisation and its "
                                                            f"reference: {tid}")
        out.append((name, f"{tid}: zeta(t) of the DDP against {ref_note} (paper Fig. 5)."))
    name = f"rigidity_{tid}.png"
    F.rigidity_figure(folder / name, [(e.method.name, e.method.label, e.scores.t, e.scores.rigidity) for e in es],
                      title=f"Rigidity over time: {tid}")
    out.append((name, f"{tid}: rigidity index kappa_inv along each method's motion (0 at a type II singularity)."))
    if disturbance:
        curves, missing = [], []
        for e in es:
            r = e.scores.disturbance_result
            if r is not None:
                curves.append((e.method.name, e.method.label, np.asarray(r.t), np.asarray(r.error_mm),
                               np.asarray(r.error_deg), bool(getattr(r, "completed", True))))
            else:
                missing.append((e.method.label, "plan leaves the reachable set" if not e.scores.reachable
                                else "no simulation"))
        name = f"disturbance_{tid}.png"
        F.disturbance_figure(folder / name, curves, moment=robot.params.disturbance_moment, missing=missing,
                             title=f"End-effector error under {robot.params.disturbance_moment:+.1f} N m: {tid}")
        out.append((name, f"{tid}: position and orientation error of the tracking-controlled forward simulation "
                          "under the paper's disturbance (a curve that stops early reached a singularity)."))
    return out


def write_documents(folder, robot, methods, tasks, entries, unavailable, *, disturbance: bool, quick: bool,
                    progress: bool = True, t_start: float | None = None, command: str | None = None,
                    jobs: int = 1, extra_sections=()):
    """Draw the figures and write ``report.md`` and ``report.html``; returns ``(findings, files)``.

    ``extra_sections``: callables ``folder -> blocks`` whose blocks go before "Reproduce" (their figures drawn
    into ``folder`` and listed with the files).
    """
    task_ids = [t.task_id for t in tasks if t.task_id in BENCHMARK_TASKS]
    files, figs = [], {}
    for tid in task_ids:
        figs[tid] = _task_figures(folder, robot, tid, entries, disturbance)
        files += [f for f, _ in figs[tid]]
    heldout = [e for e in entries if e.task.task_id == "random"]
    if heldout:
        vals = {m.name: {k: np.array([e.record[k] for e in heldout if e.method is m], float)
                         for k in ("peak_effort_ratio", "min_rigidity", "disturbed_final_error_mm")} for m in methods}
        F.heldout_figure(folder / "heldout.png", [(m.name, m.label) for m in methods], vals,
                         title=f"Held-out random tasks ({len({e.task.seed for e in heldout})} seeds)")
        files.append("heldout.png")
    results = {(e.method.name, e.task.task_id): e.record for e in entries
               if e.task.task_id in BENCHMARK_TASKS and not e.error}
    for m in methods:
        recs = [e.record for e in heldout if e.method is m and not e.error]
        if recs:
            results[(m.name, "random")] = recs
    findings = judge_findings(results)

    blocks = [Heading("pkm-env comparison report: redundancy resolution of the 3PRRR", 1)]
    seeds = sorted({e.task.seed for e in heldout})
    scope = (f"the benchmark tasks {', '.join(f'`{t}`' for t in task_ids)}"
             + (f" and {len(seeds)} held-out random tasks (seeds {seeds[0]}..{seeds[-1]})" if seeds else
                " only (`--quick`: no held-out random suite)"))
    by_group = "; ".join(f"{GROUP_TITLES[g].split(' (')[0].lower()}: "
                         + ", ".join(f"**{m.label}** (`{m.name}`)" for m in methods if method_group(m) == g)
                         for g in groups_present(methods))
    blocks.append(Paragraph(
        f"Methods ({by_group}), on {scope}. Every number comes "
        "from `pkm_env.scores.score_motion` (SPEC section 6) on the motion each method produced, sampled at 1 ms; "
        f"the disturbed errors come from the forward simulation under the paper's "
        f"{robot.params.disturbance_moment:+.1f} N m moment on alpha with the saturated tracking controller"
        + ("" if disturbance else " (**not run**: the disturbed simulation is unavailable, so those columns are n/a)")
        + ". The robot is the prototype of SPEC section 3 (effort limits 0.9 N m and 500 N, zeta stroke "
        f"+-{1e3 * robot.params.zeta_max:.0f} mm)."))
    if unavailable:
        blocks.append(Paragraph("Not run (unavailable): " + "; ".join(f"`{n}`: {why}" for n, why in unavailable)
                                + "."))
    failed = [e for e in entries if e.error]
    if failed:
        blocks.append(Paragraph(f"{len(failed)} run(s) raised an error and score n/a: " + "; ".join(
            f"`{e.method.name}` on `{e.task.task_id}`{'' if e.task.seed is None else f' #{e.task.seed}'}: "
            f"{e.error[:120]}" for e in failed[:8]) + ("; ..." if len(failed) > 8 else "") + "."))
    blocks.append(Heading("The paper's findings"))
    blocks.append(Paragraph(
        f"Thresholds, fixed in `training/report/findings.py`: a plan keeps rigidity when its minimum kappa_inv "
        f">= {RIGID_MIN}; it succeeds under the disturbance when the simulation reaches no singularity and its "
        f"final error is <= {PRECISE_MM} mm and <= {PRECISE_DEG} deg; feasible is SPEC section 6's (every "
        "|effort| <= its limit, stroke and speed limits respected, no sign change of det(A_hat)). Judged on the "
        "benchmark tasks" + ("; each sentence ends with how often the same statement holds on the held-out suite."
                             if heldout else ".")))
    blocks.append(Bullets(tuple(f.sentence() for f in findings)))
    blocks.append(Heading("Summary table"))
    blocks.append(Paragraph("One row per method and benchmark task. " + _GROUP_NOTE + " The time column is the "
                            "only one that varies between runs."))
    blocks += summary_blocks(entries, task_ids)
    for tid in task_ids:
        blocks.append(Heading(f"Task `{tid}`"))
        for fname, cap in figs[tid]:
            blocks.append(Figure(fname, cap))
        blocks.append(_full_table(entries, tid))
    if heldout:
        blocks.append(Heading("Held-out random tasks"))
        blocks.append(_heldout_table(entries, methods))
        blocks.append(Figure("heldout.png", "Distributions over the held-out suite (boxes: quartiles; "
                                            "infinite values left out of the boxes, counted in the table)."))
    for section in extra_sections:           # e.g. the robust suite's table (training.robustness.report_blocks)
        more = section(folder)
        blocks += more
        files += [b.filename for b in more if isinstance(b, Figure)]
    blocks.append(Heading("Reproduce"))
    elapsed = time.perf_counter() - t_start if t_start is not None else math.nan
    command = command or f"pkm report{' --quick' if quick else ''}"
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    blocks.append(Paragraph(f"`{command}` wrote this folder in {elapsed:.0f} s of wall time with {jobs} worker "
                            f"process(es) on {cpus} usable CPU(s), figures included. Files: `report.md`, "
                            "`report.html` (figures embedded), the PNGs, `scores.json` and `scores.csv` "
                            "(every record, per task and seed). See "
                            "`docs/report.md`."))
    if heldout:
        blocks.append(Heading("Appendix: every held-out task"))
        rows = tuple((f"random #{e.task.seed}", method_group(e.method), e.method.label,
                      fmt_share(e.record.get("override_rate")))
                     + tuple(fmt(e.record[k]) for k, _ in SUMMARY_COLUMNS)
                     for e in sorted(heldout, key=lambda e: (e.task.seed, GROUPS.index(method_group(e.method)))))
        blocks.append(Table(("task", "group", "method", OVERRIDE_COLUMN) + tuple(c for _, c in SUMMARY_COLUMNS), rows,
                            caption="The summary columns for every method and held-out task (all the scores: "
                                    "`scores.csv`)."))
    (folder / "report.md").write_text(to_markdown(blocks))
    (folder / "report.html").write_text(to_html(blocks, folder, title="pkm-env comparison report"))
    return findings, files + ["report.md", "report.html"]
