"""docs/results.md's "Policies, by group" paragraph: every "`name` ... NN % / 0.xxx" pair is a held-out result.

A zoo folder's pair comes from ``training/zoo/<name>/eval.json``, a planner's from
``training/evaluations/<name>-heldout.json`` (both written by ``python -m training.evaluate``); the test
fails when a number there no longer matches the file it quotes.
"""

import json
import re

from .helpers import ROOT, results_paragraph

PAIR = re.compile(r"`(?P<name>[a-z0-9-]+)`[^`%]*?(?P<succ>\d+) % / (?P<rig>0\.\d{3})")


def _summary(name: str) -> dict:
    folder = ROOT / "training" / "zoo" / name / "eval.json"
    path = folder if folder.is_file() else ROOT / "training" / "evaluations" / f"{name}-heldout.json"
    assert path.is_file(), f"docs/results.md names {name!r}: neither a zoo folder nor a planner evaluation"
    return json.loads(path.read_text())["summary"]["random"]


def test_every_pair_in_the_policies_paragraph_is_its_eval_json():
    pairs = list(PAIR.finditer(results_paragraph("Policies, by group")))
    names = {m["name"] for m in pairs}
    assert {"ddp-effort", "optimal", "ppo-accel-minrig", "ppo-accel-minrig-fallback-optimal"} <= names, names
    for m in pairs:
        summary = _summary(m["name"])
        assert int(m["succ"]) == round(100 * summary["success_rate"]), m["name"]
        assert float(m["rig"]) == round(summary["mean_min_rigidity"], 3), m["name"]
