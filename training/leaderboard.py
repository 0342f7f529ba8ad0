"""The leaderboard: every method on the 1000-task test set, in the report's groups, best first.

``pkm leaderboard [--check]`` (or ``python -m training.leaderboard``) reads the test-set evaluation files
(:data:`training.test_set.TEST_DIR`, written by ``python -m training.evaluate METHOD --suite test``) and
writes ``docs/leaderboard.md`` and the README's block between :data:`BEGIN` and :data:`END`. One row per
method, in groups (planners, learned: a network alone, a model-based filter alone, learned + filter),
each sorted by success: the success with its Wilson 95 % interval, the mean min rigidity (a failed task
counts 0), the paired success gap to the best planner with its 95 % interval, the median compute per task
and, for a filter, its override rate (SPEC section 8). ``--check`` writes nothing and exits 1 when either
file is stale (a test does the same).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from pkm_env.errors import InvalidInputError

from .generated import check_main, sync
from .report.groups import GROUP_TITLES, GROUPS
from .report.readme import replace_block
from .test_set import _Z, TEST_DIR, load_results, wilson_interval

__all__ = ["BEGIN", "END", "DOC", "README", "RETIRED", "best_planner", "leaderboard", "retired_folders",
           "retired_table", "page", "write", "main"]

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "leaderboard.md"
README = ROOT / "README.md"
#: the retired zoo folders: name, group, algo, their last figures and the commit that still holds each
RETIRED = ROOT / "training" / "evaluations" / "retired.json"
BEGIN = "<!-- leaderboard: written by pkm leaderboard; do not edit -->"
END = "<!-- end of leaderboard -->"
_COMMAND = "pkm leaderboard"


def best_planner(results: dict) -> str:
    """The planner with the highest test-set success (ties: the larger mean min rigidity, then the name)."""
    names = [n for n, r in results.items() if r["group"] == "planner"]
    if not names:
        raise InvalidInputError("the leaderboard needs a planner's test-set file to compare against; have "
                                f"{sorted(results)}")
    return sorted(names, key=lambda n: (-results[n]["success"].mean(), -results[n]["rigidity"].mean(), n))[0]


def leaderboard(results: dict | None = None) -> str:
    """The markdown table (one per group, under its title) of ``results`` (:func:`load_results` by default)."""
    results = load_results(TEST_DIR) if results is None else results
    ref_name = best_planner(results)
    ref = results[ref_name]
    out = []
    for group in GROUPS:
        rows = [(n, r) for n, r in results.items() if r["group"] == group]
        if not rows:
            continue
        rows.sort(key=lambda nr: (-nr[1]["success"].mean(), -nr[1]["rigidity"].mean(), nr[0]))
        out += [f"**{GROUP_TITLES[group]}**", "",
                f"| rank | method | success [95 %] | mean min rigidity | success - `{ref_name}` [95 %] | "
                "median compute per task [s] | override rate |", "|---|---|---|---|---|---|---|"]
        for rank, (name, r) in enumerate(rows, 1):
            n, k = len(r["success"]), int(r["success"].sum())
            lo, hi = wilson_interval(k, n)
            if name == ref_name:
                gap = "(the best planner)"
            else:
                d = r["success"].astype(float) - ref["success"].astype(float)
                se = d.std(ddof=1) / math.sqrt(n)
                gap = f"{100 * d.mean():+.1f} [{100 * (d.mean() - _Z * se):+.1f}, {100 * (d.mean() + _Z * se):+.1f}]"
            c = r["compute_s"]
            compute = f"{np.median(c):.3g}" if np.all(np.isfinite(c)) else "-"
            override = "" if r.get("override_rate") is None else f"{100 * r['override_rate']:.1f} %"
            out.append(f"| {rank} | `{name}` | {100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
                       f"{r['rigidity'].mean():.3f} | {gap} | {compute} | {override} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def retired_folders(path=RETIRED) -> list:
    """The retired zoo folders of :data:`RETIRED`: dicts of ``name``, ``commit``, ``group``, ``algo``, figures."""
    return json.loads(Path(path).read_text())["folders"]


def retired_table(path=RETIRED) -> str:
    """The table of the retired zoo folders (:data:`RETIRED`): their last figures and the commit that holds each."""
    rows = retired_folders(path)
    out = ["| policy | group | algo, action mode | held-out success / mean min rigidity | test set | in commit |",
           "|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (GROUPS.index(r["group"]), -r["heldout"]["success_rate"], r["name"])):
        h, t = r["heldout"], r.get("test")
        test = "" if not t else f"{100 * t['success_rate']:.1f} % / {t['mean_min_rigidity']:.3f}"
        out.append(f"| `{r['name']}` | {r['group']} | {r['algo']}, {r['action_mode']} | "
                   f"{100 * h['success_rate']:.0f} % / {h['mean_min_rigidity']:.3f} | {test} | `{r['commit'][:10]}` |")
    return "\n".join(out) + "\n"


def page(table: str) -> str:
    """``docs/leaderboard.md``: the table with how it is made and how to enter it, and the retired folders."""
    return (f"# Leaderboard: the 1000-task test set\n\n"
            f"Written by `{_COMMAND}` from the evaluation files in `training/evaluations/test/` (random tasks of "
            f"seeds 20000-20999, never used to select anything); a test fails when this page or the README's copy "
            f"no longer matches them. Success: the episode ends at the end of the path with every limit kept "
            f"(SPEC section 6); the interval is Wilson's. The gap to the best planner is paired (the same tasks), "
            f"with a normal 95 % interval. Compute per task: planning, or all `predict` calls plus `reset`, as "
            f"measured in the evaluation run (two processes on the 2-core machine). A filter's override rate is "
            f"the share of control steps where it replaced the network's command.\n\n"
            f"To enter: `python -m training.evaluate YOUR_POLICY_FOLDER --suite test --workers 2 --out "
            f"training/evaluations/test/NAME.json`, `gzip -n` it, then `{_COMMAND}`.\n\n{table}\n"
            f"## Retired policies\n\nThe zoo keeps the leader of each group and the policies the documents use as "
            f"examples. The others were retired from the tree (issue 28); each is still in the repository's "
            f"history (`git checkout COMMIT -- training/zoo/NAME`), with its last figures (held-out suite: its "
            f"`eval.json`; test set: `training/evaluations/test-retired/`), from `{RETIRED.relative_to(ROOT)}`:"
            f"\n\n{retired_table()}")


def write(check: bool = False) -> list[str]:
    """Write (or with ``check`` only compare) ``docs/leaderboard.md`` and the README block; the stale files."""
    table = leaderboard()
    readme = README.read_text()
    texts = {DOC: page(table),
             README: replace_block(readme, table.rstrip("\n"), source=str(README), start=BEGIN, end=END)}
    return [str(path) for path, text in texts.items() if sync(path, text, check)]


def main(argv=None) -> int:
    """Command line: write the leaderboard (``--check``: exit 1 if a file is stale, writing nothing)."""
    return check_main(write, argv, prog="pkm leaderboard", description=__doc__.splitlines()[0], what="a file")


if __name__ == "__main__":
    sys.exit(main())
