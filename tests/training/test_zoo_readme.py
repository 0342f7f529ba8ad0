"""training/zoo/README.md: every folder's held-out success / rigidity (and override rate) is its eval.json's."""

import json
import re
from pathlib import Path

from training import BEST_NETWORK

ZOO = Path(__file__).resolve().parents[2] / "training" / "zoo"
ROW = re.compile(r"^\| `(?P<name>[^`]+)` \|.*\| (?P<succ>\d+) % / (?P<rig>\d\.\d{3}) \|(?: (?P<ovr>[\d.]+) % \|)?$")


def test_zoo_readme_rows_match_each_eval_json():
    rows = [m for line in (ZOO / "README.md").read_text().splitlines() if (m := ROW.match(line.strip()))]
    folders = sorted(p.name for p in ZOO.iterdir() if (p / "eval.json").is_file())
    assert sorted(m["name"] for m in rows) == folders, "every zoo folder has one README row"
    for m in rows:
        summary = json.loads((ZOO / m["name"] / "eval.json").read_text())["summary"]["random"]
        assert int(m["succ"]) == round(100 * summary["success_rate"]), m["name"]
        assert float(m["rig"]) == round(summary["mean_min_rigidity"], 3), m["name"]
        if m["ovr"] is not None:
            assert float(m["ovr"]) == round(100 * summary["override_rate"], 1), m["name"]


def test_every_folder_has_a_fresh_model_card():
    """Each zoo folder's README.md is what `python -m training.zoo_cards` writes from the folder's files."""
    from training import zoo_cards

    assert zoo_cards.write(check=True) == [], "run `python -m training.zoo_cards` and commit the cards"
    text = (ZOO / BEST_NETWORK / "README.md").read_text()
    for part in ("## What it learned from", "## How to reproduce it", "pkm train --algo distil", "test set",
                 "![learning_curve.png](learning_curve.png)"):
        assert part in text, part
