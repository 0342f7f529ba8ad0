"""Run every method on every task, score with the one score function, and write the report folder.

``build_report`` is what ``pkm report`` calls. The output folder gets a marker file (:data:`MARKER`)
listing what it wrote; a folder that exists, is not empty and has no marker is never written into
unless ``force=True``. Everything is deterministic except the wall-time columns.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from baselines.parallel import fan_out
from pkm_env import Robot
from pkm_env.errors import InvalidInputError
from pkm_env.scores import SCORE_KEYS, score_motion
from pkm_env.tasks import HELDOUT_SEEDS, make_task

from .compose import write_documents
from .groups import group_order, method_group
from .keys import BENCHMARK_TASKS, EXTRA_KEYS
from .methods import FixedMethod, PlannerMethod, PolicyMethod, available_methods
from .readme import readme_block

__all__ = ["MARKER", "SUMMARY_BLOCK", "BENCHMARK_TASKS", "TASKS_DIR", "ReportOutputError", "Entry", "ReportResult",
           "prepare_folder", "run_entries", "report_task", "record_of", "build_report"]

#: name of the marker file that says "this folder was written by pkm report"
MARKER = ".pkm-report"
#: the README summary block of the run (Markdown; ``pkm report --quick --update-readme`` copies it)
SUMMARY_BLOCK = "readme_summary.md"
TIME_KEYS = ("compute_time_s", "wall_time_s")


class ReportOutputError(InvalidInputError):
    """The output folder exists, is not empty and was not created by ``pkm report`` (pass ``force``)."""


@dataclass(eq=False)
class Entry:
    """One method on one task: the motion, its scores (per-sample arrays kept for benchmark tasks only)."""

    method: object
    task: object
    record: dict
    motion: object = None
    scores: object = None
    error: str = ""


@dataclass(eq=False)
class ReportResult:
    """What :func:`build_report` wrote: the folder, the files, the entries and the wall time."""

    folder: Path
    files: list
    entries: list
    unavailable: list
    elapsed_s: float
    findings: list = field(default_factory=list)
    #: the README summary block of this run (:func:`training.report.readme.readme_block`), also in
    #: :data:`SUMMARY_BLOCK` in the folder
    readme_block: str = ""


def prepare_folder(out, *, force: bool = False) -> Path:
    """Create or reuse the output folder ``out`` (see the module docstring); returns its path.

    A folder with the marker has the files the marker lists removed first (a previous report).
    """
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ReportOutputError(f"--out {str(p)!r} is a file, not a folder")
    if p.is_dir():
        marker = p / MARKER
        if marker.is_file():
            try:
                old = json.loads(marker.read_text()).get("files", [])
            except (OSError, ValueError):
                old = []
            for name in old:
                f = p / name
                if f.is_file() and f.parent.resolve() == p.resolve():
                    f.unlink()
        elif any(f.name != TASKS_DIR for f in p.iterdir()) and not force:   # TASKS_DIR: a run to resume
            raise ReportOutputError(f"--out {str(p)!r} exists, is not empty and was not written by pkm report "
                                    f"(no {MARKER} file); choose another folder or pass --force to write into it")
    p.mkdir(parents=True, exist_ok=True)
    return p


def _write_marker(folder: Path, files) -> None:
    (folder / MARKER).write_text(json.dumps({"created_by": "pkm report", "files": sorted(files)}, indent=1) + "\n")


def record_of(method, task, motion, scores) -> dict:
    """The row of one (method, task): score keys, extra effort ratios, times, and what the method said.

    Also the method's ``group`` and ``filter`` (:mod:`training.report.groups`) and, for a filtered
    policy, ``filter_overrides`` and ``override_rate`` (None and NaN for every other method).
    """
    rec = {"method": method.name, "label": method.label, "kind": method.kind, "group": method_group(method),
           "filter": method.filter, "task_id": task.task_id, "seed": task.seed}
    rec.update(scores.as_dict())
    ratio = np.asarray(scores.effort_ratio)
    rec["peak_theta_torque_ratio"] = float(np.max(ratio[:, :3]))
    rec["peak_zeta_force_ratio"] = float(np.max(ratio[:, 3:]))
    rec["peak_zeta_force_N"] = float(np.max(np.abs(np.asarray(scores.efforts)[:, 3:])))
    rec.update({"compute_time_s": motion.compute_time_s, "compute_kind": motion.compute_kind,
                "success": motion.success, "message": motion.message, "nit": motion.nit})
    overrides = motion.diagnostics.get("filter_overrides") if method.kind == "policy" else None
    rec.update({"filter_overrides": overrides,
                "override_rate": float(motion.diagnostics.get("override_rate", math.nan))
                if overrides is not None else math.nan})
    return rec


def _failed_record(method, task, error: str) -> dict:
    rec = {"method": method.name, "label": method.label, "kind": method.kind, "group": method_group(method),
           "filter": method.filter, "task_id": task.task_id, "seed": task.seed}
    rec.update({k: math.nan for k in SCORE_KEYS + EXTRA_KEYS})
    rec.update({"feasible": False, "compute_time_s": math.nan, "compute_kind": "", "success": False,
                "message": error, "nit": 0, "filter_overrides": None, "override_rate": math.nan})
    return rec


def _run_one_task(robot, methods, task, disturbance: bool, keep: bool) -> list:
    """Run and score every method on one task, in order; ``[(record, motion, scores, error), ...]``."""
    out, shared = [], {}
    for method in methods:
        t0 = time.perf_counter()
        try:
            motion = method.run(robot, task, shared)
            scores = score_motion(robot, task, motion.t, motion.zeta, motion.zetadot, motion.zetaddot,
                                  disturbance=disturbance)
        except Exception as exc:  # noqa: BLE001 - one failing method must not sink the report; it is listed
            err = f"{type(exc).__name__}: {exc}"
            out.append((_failed_record(method, task, err), None, None, err))
            continue
        rec = record_of(method, task, motion, scores)
        rec["wall_time_s"] = time.perf_counter() - t0
        out.append((rec, motion if keep else None, scores if keep else None, ""))
    return out


#: folder inside the report folder holding the per-task results until the report is written (``resume``)
TASKS_DIR = ".pkm-report-tasks"
#: per worker process: the robot per parameters and the loaded policy methods per folder
_WORKER_CACHE: dict = {}


def _recipe(method):
    """A picklable, comparable description of ``method`` that a worker rebuilds it from; None: run it here."""
    if type(method) is PlannerMethod:
        return ("planner", method.name, dict(method.options))
    if type(method) is FixedMethod:
        return ("reference", method.name)
    if type(method) is PolicyMethod and (method.folder / "meta.json").is_file():
        return ("policy", str(method.folder.resolve()))
    return None                              # a method object of another class, or a policy held in memory


def _rebuild(recipe):
    kind = recipe[0]
    if kind == "planner":
        return PlannerMethod(recipe[1], **recipe[2])
    if kind == "reference":
        return FixedMethod()
    key = ("policy", recipe[1])
    if key not in _WORKER_CACHE:             # loaded once per worker, as in the main process
        _WORKER_CACHE[key] = PolicyMethod(recipe[1])
    return _WORKER_CACHE[key]


def report_task(spec: dict) -> list:
    """The fan-out unit of :func:`run_entries`: every shipped method on one task, ``[(record, motion, scores, error)]``.

    ``spec``: ``params`` (the robot's :class:`pkm_env.RobotParams`), ``methods`` (recipes, see
    :func:`_recipe`), ``task`` (``(task_id, seed)``), ``disturbance``, ``keep`` (keep Motion and Scores).
    """
    key = ("robot", spec["params"])
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = Robot(spec["params"])
    robot = _WORKER_CACHE[key]
    task_id, seed = spec["task"]
    task = make_task(task_id, robot=robot) if seed is None else make_task(task_id, seed=seed, robot=robot)
    return _run_one_task(robot, [_rebuild(r) for r in spec["methods"]], task, spec["disturbance"], spec["keep"])


def run_entries(robot, methods, tasks, *, disturbance: bool = True, keep_samples=BENCHMARK_TASKS,
                progress: bool = True, jobs: int = 1, ray_address: str | None = None, results_dir=None,
                resume: bool = False) -> list[Entry]:
    """Run and score every method on every task, with a tqdm progress bar (one tick per task) on stderr.

    A method that raises on a task gives a row with NaN scores and the error message (the report lists it).
    The Motion and Scores objects are kept only for tasks whose id is in ``keep_samples``. The tasks are
    fanned out with :func:`baselines.parallel.fan_out`: ``jobs`` worker processes (1: in this process), or
    a Ray cluster (``ray_address``); ``results_dir`` and ``resume`` keep each task's results on disk so
    that an interrupted run continues. Planners, the reference and policy folders run in the workers
    (each rebuilt there); method objects of other classes and policies held in memory run in this
    process. The entries come back in the same order, with the same numbers (all but the wall times),
    wherever they ran.
    """
    recipes = [_recipe(m) for m in methods]
    shipped = [m for m, r in zip(methods, recipes) if r is not None]
    local = [m for m, r in zip(methods, recipes) if r is None]
    specs = [{"params": robot.params, "methods": [r for r in recipes if r is not None],
              "task": (task.task_id, task.seed), "disturbance": bool(disturbance),
              "keep": task.task_id in keep_samples} for task in tasks]
    _WORKER_CACHE[("robot", robot.params)] = robot       # in this process (serial): the caller's objects
    for m, r in zip(methods, recipes):
        if r is not None and r[0] == "policy":
            _WORKER_CACHE[r] = m
    theirs = fan_out(report_task, specs, workers=jobs, ray_address=ray_address, results_dir=results_dir,
                     resume=resume, progress=progress, desc="pkm report") if shipped \
        else [[] for _ in tasks]
    from tqdm import tqdm

    mine = [_run_one_task(robot, local, task, disturbance, task.task_id in keep_samples)
            for task in tqdm(tasks, desc="pkm report (in this process)", unit="task", file=sys.stderr,
                             disable=not (progress and local), dynamic_ncols=True)] if local else [[] for _ in tasks]
    entries = []
    for task, th, mi in zip(tasks, theirs, mine):
        rows = dict(zip([id(m) for m in shipped], th)) | dict(zip([id(m) for m in local], mi))
        for m in methods:
            rec, motion, scores, err = rows[id(m)]
            entries.append(Entry(m, task, rec, motion, scores, err))
    return entries


def _json_value(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _write_tables(folder: Path, entries) -> list[str]:
    """``scores.json`` (every record; NaN/Infinity as Python's json writes them) and ``scores.csv``."""
    records = [{k: _json_value(v) for k, v in e.record.items()} for e in entries]
    (folder / "scores.json").write_text(json.dumps(records, indent=1) + "\n")
    keys = list(records[0]) if records else []
    with open(folder / "scores.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in records:
            w.writerow(r)
    return ["scores.json", "scores.csv"]


def build_report(out="report", *, quick: bool = False, force: bool = False, methods=None, task_ids=None,
                 heldout_seeds=None, disturbance: bool | None = None, progress: bool = True, zoo_dir=None,
                 robot=None, include_fixed: bool = True, jobs: int = 1, command: str | None = None,
                 ray_address: str | None = None, resume: bool = False, extra_sections=()) -> ReportResult:
    """Build the comparison report into the folder ``out``.

    Parameters
    ----------
    out : path
        Output folder (created; see :func:`prepare_folder` for the overwrite rule).
    quick : bool
        Benchmark tasks only (no held-out random suite).
    force : bool
        Write into an existing non-empty folder that has no report marker.
    methods : sequence of str, optional
        Method names to run (default: every planner, every shipped policy, and ``fixed``).
    task_ids : sequence of str, optional
        Benchmark task ids (default both).
    heldout_seeds : iterable of int, optional
        Seeds of the held-out ``random`` tasks (default :data:`pkm_env.tasks.HELDOUT_SEEDS`; none if quick).
    disturbance : bool, optional
        Run the disturbed forward simulation of :mod:`pkm_env.disturbance` (default: True).
    progress : bool
        Show a tqdm progress bar on stderr.
    zoo_dir : path, optional
        Folder of shipped policies (default ``training/zoo``).
    robot : Robot, optional
        Default the prototype.
    include_fixed : bool
        Add the constant-zeta reference.
    jobs : int
        Worker processes for the tasks (1: all in this process). The numbers do not depend on it; the
        planning times do when the workers share cores.
    command : str, optional
        The command line to print in the report's "Reproduce" section (default: built from ``quick``).
    ray_address : str, optional
        Run the tasks on Ray instead (a cluster address, or ``"local"``); see :func:`run_entries`.
    resume : bool
        Keep the per-task results an interrupted run left in ``out/.pkm-report-tasks`` and run the rest.
    extra_sections : sequence of callables ``folder -> blocks``, optional
        More sections of the document (``pkm report`` without ``--quick`` adds the robust suite's,
        :func:`training.robustness.report_blocks`).

    Returns
    -------
    ReportResult

    """
    t_start = time.perf_counter()
    robot = robot if robot is not None else Robot()
    unavailable = []
    if disturbance is None:                  # pkm_env.disturbance is part of the core package
        disturbance = True
    task_ids = tuple(task_ids) if task_ids is not None else BENCHMARK_TASKS
    for tid in task_ids:
        if tid not in BENCHMARK_TASKS:
            raise InvalidInputError(f"task_ids: {tid!r} is not a benchmark task; valid: {', '.join(BENCHMARK_TASKS)}")
    seeds = [] if quick else list(heldout_seeds if heldout_seeds is not None else HELDOUT_SEEDS)
    tasks = [make_task(tid, robot=robot) for tid in task_ids] + [make_task("random", seed=int(s), robot=robot)
                                                                 for s in seeds]
    meths, unavail = available_methods(methods, zoo_dir=zoo_dir, include_fixed=include_fixed)
    meths = sorted(meths, key=lambda m: group_order(method_group(m)))     # tables and figures by group
    unavailable += unavail
    if not meths:
        raise InvalidInputError(f"no method to run; unavailable: {unavailable}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise InvalidInputError(f"jobs must be an integer >= 1, got {jobs!r}")
    folder = prepare_folder(out, force=force)       # only once the inputs are known to be good
    entries = run_entries(robot, meths, tasks, disturbance=disturbance, progress=progress, jobs=jobs,
                          ray_address=ray_address, results_dir=folder / TASKS_DIR, resume=resume)
    files = _write_tables(folder, entries)
    findings, doc_files = write_documents(folder, robot, meths, tasks, entries, unavailable,
                                          disturbance=disturbance, quick=quick, progress=progress,
                                          t_start=t_start, command=command, jobs=jobs,
                                          extra_sections=extra_sections)
    files += doc_files
    block = readme_block(entries, [t for t in task_ids], findings)
    (folder / SUMMARY_BLOCK).write_text(block)
    files.append(SUMMARY_BLOCK)
    elapsed = time.perf_counter() - t_start
    _write_marker(folder, files)
    shutil.rmtree(folder / TASKS_DIR, ignore_errors=True)
    return ReportResult(folder, files, entries, unavailable, elapsed, findings, block)
