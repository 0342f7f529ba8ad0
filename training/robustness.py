"""The robust suite's table and figure: every method on sampled true robots (issue 29).

``python -m training.robustness [--check]`` (or ``pkm robustness``) reads the robust-suite files of
:data:`ROBUST_DIR` (written by ``python -m training.evaluate METHOD --suite robust --model-error E ...``,
then ``gzip -n``) and the nominal test-set files (:data:`training.test_set.TEST_DIR`), and writes the
block of ``docs/robustness.md`` between :data:`BEGIN` and :data:`END` and the figure
``docs/img/robustness.png``. ``--check`` writes nothing and exits 1 when the block is stale (a test does
the same).

- The table: each method at the 10 % model error (``model_error=0.1``: every parameter group of
  :mod:`pkm_env.model_error` within +-10 %), the paper's disturbance applied: success with its Wilson
  95 % interval over the episodes (tasks x robots; the robots of a task are not independent, so the
  interval is optimistic), the nominal success on the same tasks (the test-set file, each task weighted by
  its robots), the share of it kept, the mean min rigidity (0 for a terminated episode, as on the
  leaderboard; an episode over an effort limit keeps its rigidity), the mean of the disturbed run's
  largest position error over the successes and, for a filter, its override rate; the groups are SPEC
  section 8's (a network behind a model-based filter is "learned + filter").
- The figure: success and mean min rigidity against the model error (0, 5, 10, 20 %) on the first 100
  test tasks x 5 robots, one line per method with a file at every level. The 0 % point is the test-set
  file (the robust suite at 0 gives the nominal scores, tested).
"""

from __future__ import annotations

import gzip
import json
import math
import sys
from pathlib import Path

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.tasks import TEST_SEEDS

from .generated import check_main, sync
from .report.document import Figure, Heading, Paragraph, Table
from .report.readme import replace_block
from .test_set import DOC_GROUP_NAMES, TEST_DIR, _group, load_results, wilson_interval

__all__ = ["ROBUST_DIR", "DOC", "FIGURE", "BEGIN", "END", "load_robust", "nominal_results", "robust_rows",
           "robust_table", "sweep", "sweep_table", "figure", "block", "write", "main"]

ROOT = Path(__file__).resolve().parents[1]
ROBUST_DIR = ROOT / "training" / "evaluations" / "robust"
DOC = ROOT / "docs" / "robustness.md"
FIGURE = ROOT / "docs" / "img" / "robustness.png"
BEGIN = "<!-- robust table: written by python -m training.robustness; do not edit -->"
END = "<!-- end of robust table -->"
#: the model error of the table, and the levels and tasks of the figure
TABLE_LEVEL, LEVELS, SWEEP_TASKS = 0.1, (0.0, 0.05, 0.1, 0.2), 100


def load_robust(directory=ROBUST_DIR) -> dict:
    """``{(name, model_error): arrays}`` of the robust-suite files: ``name`` is the file's policy spec's last part.

    Arrays over the episodes in the file's order: ``seeds``, ``robot_seeds``, ``success`` (bool),
    ``rigidity`` (min rigidity, 0 where the episode terminated, as on the leaderboard) and ``disturbed_mm``
    (NaN where not simulated); plus ``policy``, ``group`` and the file's ``override_rate`` (a filter's, else
    None). Raises :class:`InvalidInputError` for a file that is not a robust suite's.
    """
    out = {}
    for path in sorted(Path(directory).glob("*.json.gz")):
        try:
            data = json.loads(gzip.decompress(path.read_bytes()))
            tasks, level = data["tasks"], float(data["env_kwargs"]["model_error"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, OSError, EOFError) as err:
            raise InvalidInputError(f"{path}: not a robust-suite evaluation file ({err})") from err
        if data.get("suite") != "robust":
            raise InvalidInputError(f"{path}: suite {data.get('suite')!r}, expected 'robust'")
        name = Path(str(data["policy"]).removeprefix("fallback:")).name
        if data["policy"].startswith("fallback:"):
            name = "fallback-" + name
        for key, value in (data.get("env_overrides") or {}).items():     # an ablation: another env setting
            name += f" {key}={value:g}"
        rig = [0.0 if t["terminated"] or t.get("min_rigidity") is None or not math.isfinite(t["min_rigidity"])
               else float(t["min_rigidity"]) for t in tasks]
        key = (name, level)
        if key in out:
            raise InvalidInputError(f"{path}: {name!r} at model error {level} is in the folder twice")
        out[key] = {"policy": data["policy"], "group": _group(data["policy"]),
                    "override_rate": ((data.get("summary") or {}).get("random") or {}).get("override_rate"),
                    "seeds": np.array([t["seed"] for t in tasks]),
                    "robot_seeds": np.array([t["robot_seed"] for t in tasks]),
                    "success": np.array([bool(t["success"]) for t in tasks]), "rigidity": np.array(rig),
                    "disturbed_mm": np.array([float(t.get("disturbed_max_error_mm") or math.nan)
                                              if t["success"] else math.nan for t in tasks])}
    return out


def _nominal(nominal: dict, name: str, seeds: np.ndarray, key: str):
    """The nominal test-set values ``key`` of ``name`` at ``seeds`` (None without its test-set file)."""
    r = nominal.get(name)
    if r is None:
        return None
    index = {int(s): i for i, s in enumerate(r["seeds"])}
    return np.array([r[key][index[int(s)]] for s in seeds], dtype=float)


def robust_rows(robust: dict, nominal: dict, level: float = TABLE_LEVEL) -> tuple[tuple, list]:
    """``(header, rows)`` of the methods at ``level`` (see the module docstring), best success first."""
    rows = [(name, r) for (name, lv), r in robust.items() if lv == level]
    if not rows:
        raise InvalidInputError(f"no robust-suite file at model error {level} in {ROBUST_DIR}")
    rows.sort(key=lambda nr: (-nr[1]["success"].mean(), -nr[1]["rigidity"].mean(), nr[0]))
    header = ("method", "group", "tasks x robots", f"success at {100 * level:.0f} % [95 %]",
              "nominal success, same tasks", "kept", "mean min rigidity", "disturbed max error [mm]", "override rate")
    out = []
    for name, r in rows:
        n, k = len(r["success"]), int(r["success"].sum())
        lo, hi = wilson_interval(k, n)
        robots = len(set(r["robot_seeds"].tolist()))
        nom = _nominal(nominal, name, r["seeds"], "success")
        nom_text, kept = ("-", "-") if nom is None else (f"{100 * nom.mean():.1f} %",
                                                          f"{100 * r['success'].mean() / nom.mean():.1f} %")
        dist = r["disturbed_mm"][np.isfinite(r["disturbed_mm"])]
        group = "planner" if r["group"] == "planner" else DOC_GROUP_NAMES[r["group"]]   # SPEC section 8's labels
        out.append((f"`{name}`", group, f"{n // robots} x {robots}",
                    f"{100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]", nom_text, kept,
                    f"{r['rigidity'].mean():.3f}", f"{np.mean(dist):.2f}" if dist.size else "-",
                    "" if r["override_rate"] is None else f"{100 * r['override_rate']:.1f} %"))
    return header, out


def robust_table(robust: dict, nominal: dict, level: float = TABLE_LEVEL) -> str:
    """The markdown table of :func:`robust_rows`."""
    header, rows = robust_rows(robust, nominal, level)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def sweep(robust: dict, nominal: dict) -> dict:
    """``{name: {"success": [...], "rigidity": [...]}}`` over :data:`LEVELS` on the first :data:`SWEEP_TASKS` tasks.

    Only the methods with a file at every level above 0 and a test-set file (the 0 % point).
    """
    out = {}
    for name in sorted({n for (n, _) in robust}):
        if not all((name, lv) in robust for lv in LEVELS[1:]) or name not in nominal:
            continue
        s, g = [], []
        for lv in LEVELS:              # 0 %: the nominal scores on the tasks of the first level's file
            r = robust[(name, lv or LEVELS[1])]
            keep = r["seeds"] < TEST_SEEDS.start + SWEEP_TASKS
            values = {k: r[k][keep] if lv else _nominal(nominal, name, r["seeds"][keep], k)
                      for k in ("success", "rigidity")}
            s.append(float(np.mean(values["success"])))
            g.append(float(np.mean(values["rigidity"])))
        out[name] = {"success": s, "rigidity": g}
    return out


def sweep_table(curves: dict) -> str:
    """The figure's numbers as a markdown table."""
    head = " | ".join(f"{100 * lv:.0f} %" for lv in LEVELS)
    out = [f"| method | success at {head} | mean min rigidity at {head} |",
           "|---|" + "---|" * (2 * len(LEVELS))]
    for name, c in sorted(curves.items(), key=lambda kv: -kv[1]["success"][-1]):
        out.append(f"| `{name}` | " + " | ".join(f"{100 * v:.1f} %" for v in c["success"]) + " | "
                   + " | ".join(f"{v:.3f}" for v in c["rigidity"]) + " |")
    return "\n".join(out) + "\n"


def figure(curves: dict, out=FIGURE) -> None:
    """Success and mean min rigidity against the model error, one line per method (PNG, 1200 x 500 px)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 5), dpi=100)
    x = [100 * lv for lv in LEVELS]
    for name, c in sorted(curves.items()):
        axes[0].plot(x, [100 * v for v in c["success"]], marker="o", label=name)
        axes[1].plot(x, c["rigidity"], marker="o", label=name)
    axes[0].set(xlabel="model error [%] (every parameter group within +-)", ylabel="success [%]",
                title=f"success, first {SWEEP_TASKS} test tasks x 5 true robots")
    axes[1].set(xlabel="model error [%]", ylabel="mean min rigidity (0 if terminated)", title="rigidity")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def nominal_results(robust: dict) -> dict:
    """The nominal scores by name: the test-set files, else a robust-suite file at model error 0.

    The latter for a method without a test-set file, e.g. a planner variant ``optimal:rho_effort=0.89``.
    """
    nominal = load_results(TEST_DIR)
    for (name, level), r in robust.items():
        if level == 0.0 and name not in nominal:
            nominal[name] = r
    return nominal


def _load() -> tuple[dict, dict]:
    """The robust-suite files above 0 % model error (:func:`load_robust`) and the nominal scores."""
    robust = load_robust()
    return {k: r for k, r in robust.items() if k[1] > 0.0}, nominal_results(robust)


def block() -> tuple[str, dict]:
    """The document block (both tables) and the figure's curves, from the files."""
    robust, nominal = _load()
    curves = sweep(robust, nominal)
    text = (f"At {100 * TABLE_LEVEL:.0f} % model error, with the paper's disturbance:\n\n"
            f"{robust_table(robust, nominal)}\n"
            f"Against the size of the model error (the figure's numbers):\n\n{sweep_table(curves)}")
    return text, curves


def report_blocks(folder) -> list:
    """The robust section of ``pkm report`` (the full report): the table and the figure, drawn into ``folder``.

    Empty when there is no robust-suite file above 0 % model error. Returns document blocks
    (:mod:`training.report.document`).
    """
    robust, nominal = _load()
    if not robust:
        return []
    curves = sweep(robust, nominal)
    figure(curves, Path(folder) / "robustness.png")
    header, rows = robust_rows(robust, nominal)
    return [Heading("Robustness: sampled true robots"),
            Paragraph(f"Every method planned or acting on the nominal model, executed on true robots drawn with "
                      f"a model error of +-{100 * TABLE_LEVEL:.0f} % on every parameter group, with the paper's "
                      "disturbance (`training.evaluate --suite robust`, files in `training/evaluations/robust/`; "
                      "see `docs/robustness.md`)."),
            Table(header, tuple(rows), caption=f"At {100 * TABLE_LEVEL:.0f} % model error."),
            Figure("robustness.png", "Success and mean min rigidity against the model error.")]


def write(check: bool = False) -> list[str]:
    """Write (``check``: only compare) the block of :data:`DOC` and, when writing, :data:`FIGURE`; the stale files."""
    text, curves = block()
    doc = replace_block(DOC.read_text(), text.rstrip("\n"), source=str(DOC), start=BEGIN, end=END)
    if not check:
        figure(curves)
    return [str(DOC)] if sync(DOC, doc, check) else []


def main(argv=None) -> int:
    """Command line: write the robust table and figure (``--check``: exit 1 if stale, writing nothing)."""
    return check_main(write, argv, prog="python -m training.robustness", description=__doc__.splitlines()[0],
                      what="docs/robustness.md")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
