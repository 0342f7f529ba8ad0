"""docs/results.md's held-out results table: every row's held-out numbers and group are those of its evaluation file.

A zoo folder's row comes from ``training/zoo/<name>/eval.json`` (its group from its ``meta.json``, as the
report groups it), a planner's or a filter spec's (``fallback:NAME``) from
``training/evaluations/<name>-heldout.json``; all are written by ``python -m training.evaluate`` (or
``python -m training.ship``). The test fails when a number in the table no longer matches its file.
"""

import json
import re
from pathlib import Path

from training.report.groups import policy_group

ROOT = Path(__file__).resolve().parents[2]
HEADER = "| group | policy | random: success"
#: the docs' group names for the report's group keys
DOC_GROUP = {"learned": "learned", "filter": "model-based filter alone", "learned+filter": "learned + filter"}


def _rows():
    doc = (ROOT / "docs" / "results.md").read_text()
    start = doc.index(HEADER)
    for line in doc[start:doc.index("\n\n", start)].splitlines()[2:]:
        yield [c.strip() for c in line.strip().strip("|").split("|")]


def test_every_row_is_its_evaluation_file():
    names = []
    for cells in _rows():
        name = re.match(r"[`*]*([a-z0-9:.-]+)", cells[1]).group(1)
        folder = ROOT / "training" / "zoo" / name
        path = folder / "eval.json" if folder.is_dir() else \
            ROOT / "training" / "evaluations" / f"{name.replace(':', '-')}-heldout.json"
        assert path.is_file(), f"docs/results.md row {name!r}: no evaluation file {path}"
        s = json.loads(path.read_text())["summary"]["random"]
        want = [f"{round(100 * s['success_rate'])} %", f"{round(100 * s['terminated_rate'])} %",
                f"{s['mean_min_rigidity']:.3f}", f"{s['mean_min_rigidity_of_successes']:.3f}"]
        assert cells[2:6] == want, name
        if folder.is_dir():
            group = policy_group(json.loads((folder / "meta.json").read_text()))
            assert cells[0] == DOC_GROUP[group], (name, cells[0], group)
        names.append(name)
    assert {"ddp-effort", "optimal", "ppo-accel-minrig", "ppo-accel-minrig-fallback-optimal"} <= set(names)
