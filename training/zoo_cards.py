"""Model cards of the shipped policies: ``training/zoo/<name>/README.md``, written from the folder's own files.

``python -m training.zoo_cards [--check]`` writes (or, with ``--check``, compares and exits 1 when one is stale)
each zoo folder's card: its group (SPEC section 8), what it learned from (its ``meta.json``: the algorithm, the
teacher, the starting policy, the base policy of a filter, the members of an ensemble, the network an int16 copy
was rounded from), the commands that reproduce it (``command``, ``member_commands``, ``base_command``,
``ship_command``), its figures on the held-out suite (``eval.json``) and on the 1000-task test set
(``training/evaluations/test/<name>.json.gz``, with the Wilson interval and the median compute per task), and its
learning curves (``learning_curve*.png``). A test fails when a card no longer matches its folder.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from . import ZOO_DIR
from .generated import check_main, sync
from .leaderboard import retired_folders
from .report.groups import GROUP_TITLES, policy_group
from .test_set import TEST_DIR, load_results, wilson_interval

__all__ = ["ZOO", "card", "write", "main"]

ZOO = ZOO_DIR
_SOURCES = (("algo", "algorithm"), ("teacher", "teacher (imitated)"), ("init_policy", "started from"),
            ("base_policy", "base policy (behind the filter)"), ("members_from", "ensemble members"),
            ("dataset", "demonstrations"), ("config", "config"), ("rounded_from", "weights rounded to int16 from"),
            ("description", "what"))
_COMMANDS = ("member_commands", "base_command", "demos_command", "command", "ship_command")


def _as_list(value) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _retired() -> dict:
    """``{folder name: commit}`` of the retired zoo folders (:func:`training.leaderboard.retired_folders`)."""
    return {r["name"]: r["commit"] for r in retired_folders()}


def _source(value, retired: dict) -> str:
    """``value`` in backquotes, with where to find it again if it names a retired zoo folder."""
    name = str(value).removeprefix("training/zoo/")
    if str(value).startswith("training/zoo/") and name in retired:
        return f"`{value}` (retired; `git checkout {retired[name][:10]} -- {value}`)"
    return f"`{value}`"


def card(folder: Path, results: dict | None = None, retired: dict | None = None) -> str:
    """The Markdown card of the policy folder ``folder``.

    ``results``: :func:`training.test_set.load_results`; ``retired``: ``{name: commit}`` of the retired folders
    (default: read from :func:`training.leaderboard.retired_folders`).
    """
    folder = Path(folder)
    meta = json.loads((folder / "meta.json").read_text())
    name = folder.name
    group = policy_group(meta)
    lines = [f"# `{name}`", "", f"Group: **{GROUP_TITLES[group]}**. Env settings: `{meta.get('env_kwargs') or {}}`.",
             "", "## What it learned from", ""]
    retired = _retired() if retired is None else retired
    for key, label in _SOURCES:
        if meta.get(key) not in (None, "", [], {}):
            lines.append(f"- {label}: {', '.join(_source(v, retired) for v in _as_list(meta[key]))}")
    lines += ["", "## How to reproduce it", "", "```bash"]
    for key in _COMMANDS:
        for cmd in _as_list(meta.get(key)) if meta.get(key) else []:
            lines.append(str(cmd))
    lines += ["```", "", "## Figures", ""]
    ev = json.loads((folder / "eval.json").read_text())["summary"]["random"] if (folder / "eval.json").is_file() \
        else None
    if ev is not None:
        over = f", override rate {100 * ev['override_rate']:.1f} %" if ev.get("override_rate") is not None else ""
        lines.append(f"- held-out suite (random seeds 10000-10099, `eval.json`): success "
                     f"{100 * ev['success_rate']:.0f} %, mean min rigidity {ev['mean_min_rigidity']:.3f}{over}")
    r = (results or {}).get(name)
    if r is not None:
        n, k = len(r["success"]), int(r["success"].sum())
        lo, hi = wilson_interval(k, n)
        c = r["compute_s"]
        compute = f", median compute per task {np.median(c):.3g} s" if np.all(np.isfinite(c)) else ""
        lines.append(f"- test set (seeds 20000-20999, `training/evaluations/test/{name}.json.gz`): success "
                     f"{100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}], mean min rigidity "
                     f"{r['rigidity'].mean():.3f}{compute}")
    curves = sorted(p.name for p in folder.glob("learning_curve*.png"))
    lines += ["", "## Learning curve", ""]
    lines += [f"![{c}]({c})" for c in curves] or ["(none: nothing was trained for this folder, or it wraps a "
                                                  "trained one: see its base policy's card)"]
    return "\n".join(lines) + "\n"


def write(check: bool = False, zoo: Path = ZOO) -> list[str]:
    """Write (or with ``check`` compare) every zoo folder's ``README.md``; returns the stale ones."""
    results = load_results(TEST_DIR)
    folders = sorted(p for p in Path(zoo).iterdir() if (p / "meta.json").is_file())
    retired = _retired()
    return [str(f / "README.md") for f in folders if sync(f / "README.md", card(f, results, retired), check)]


def main(argv=None) -> int:
    """Command line: write the cards (``--check``: exit 1 when one is stale, writing nothing)."""
    return check_main(write, argv, prog="python -m training.zoo_cards", description=__doc__.splitlines()[0],
                      what="a card")


if __name__ == "__main__":
    sys.exit(main())
