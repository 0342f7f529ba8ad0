"""The leaderboard (``pkm leaderboard``): generated from the test-set files, and the copies are fresh."""

import json

import numpy as np
import pytest

from pkm_env.errors import InvalidInputError
from pkm_env.tasks import TEST_SEEDS
from training import BEST_NETWORK, leaderboard, test_set
from training.cli import main as pkm


def _file(tmp_path, name, success, rigidity, policy=None, compute=0.1):
    tasks = [{"task_id": "random", "seed": s, "success": bool(ok), "terminated": not ok, "min_rigidity": r,
              "compute_s": compute} for s, ok, r in zip(TEST_SEEDS, success, rigidity)]
    (tmp_path / f"{name}.json").write_text(json.dumps({"policy": policy or name, "suite": "test", "tasks": tasks}))


def test_docs_page_and_readme_block_are_fresh():
    """docs/leaderboard.md and the README's block equal what `pkm leaderboard` writes from today's files."""
    assert leaderboard.write(check=True) == [], "run `pkm leaderboard` and commit docs/leaderboard.md and README.md"
    assert pkm(["leaderboard", "--check"]) == 0


def test_groups_ranks_and_the_paired_gap(tmp_path):
    rng = np.random.default_rng(1)
    best = rng.random(1000) < 0.97
    _file(tmp_path, "optimal", best, np.full(1000, 0.7), compute=0.25)
    _file(tmp_path, "ddp-effort", best & (rng.random(1000) < 0.97), np.full(1000, 0.6))
    net = best & (rng.random(1000) < 0.95)
    _file(tmp_path, "net", net, np.where(net, 0.65, 0.0), policy=f"training/zoo/{BEST_NETWORK}",
          compute=0.004)
    res = test_set.load_results(tmp_path)
    assert leaderboard.best_planner(res) == "optimal"
    text = leaderboard.leaderboard(res)
    blocks = text.split("**")
    assert blocks[1] == "Planners" and blocks[3] == "Learned (a network alone)"
    planners = [line for line in blocks[2].splitlines() if line.startswith("| 1") or line.startswith("| 2")]
    assert "`optimal`" in planners[0] and "(the best planner)" in planners[0] and "| 0.25 |" in planners[0]
    d = net.astype(float) - best.astype(float)
    half = test_set._Z * d.std(ddof=1) / np.sqrt(1000)
    row = [line for line in text.splitlines() if "`net`" in line][0]
    assert f"{100 * d.mean():+.1f} [{100 * (d.mean() - half):+.1f}, {100 * (d.mean() + half):+.1f}]" in row
    lo, hi = test_set.wilson_interval(int(net.sum()), 1000)
    assert f"{100 * net.mean():.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]" in row and "| 0.004 |" in row
    with pytest.raises(InvalidInputError, match="planner"):
        leaderboard.best_planner({k: v for k, v in res.items() if k == "net"})


def test_readme_first_screen_holds_the_commands_the_picture_and_the_leaderboard():
    """The README opens with the two set-up commands, then the picture, the leaderboard and a policy run,
    all within its first screen, and links to the docs for the rest."""
    text = (leaderboard.README).read_text()
    lines = text.splitlines()
    assert lines[0] == "# pkm-env" and lines[2] == "```bash" and lines[5] == "```"
    assert lines[3].startswith("pip install -e '.[report]'") and "python -m pytest" in lines[4]
    order = [text.index(marker) for marker in ("```bash", "![", leaderboard.BEGIN, leaderboard.END,
                                               "## Run a shipped policy", "docs/results.md")]
    assert order == sorted(order)
    assert text[:text.index(leaderboard.END)].count("\n") <= 80           # the first screen (leaderboard included)
    gif = text[text.index("![") :].split("(", 1)[1].split(")", 1)[0]
    assert (leaderboard.ROOT / gif).is_file() and gif.endswith(".gif")


def test_every_retired_folder_is_in_the_commit_it_names_and_no_longer_in_the_tree():
    """The retired table's promise: `git checkout COMMIT -- training/zoo/NAME` brings each folder back."""
    import subprocess

    rows = json.loads(leaderboard.RETIRED.read_text())["folders"]
    zoo = leaderboard.ROOT / "training" / "zoo"
    assert rows and len([p for p in zoo.iterdir() if (p / "meta.json").is_file()]) <= 8    # a small zoo
    for r in rows:
        assert not (zoo / r["name"]).exists(), r["name"]
        git = subprocess.run(["git", "cat-file", "-e", f"{r['commit']}:training/zoo/{r['name']}/meta.json"],
                             cwd=leaderboard.ROOT, capture_output=True)
        assert git.returncode == 0, f"{r['name']}: not in commit {r['commit']}"
    assert f"`{rows[0]['name']}`" in leaderboard.retired_table()
