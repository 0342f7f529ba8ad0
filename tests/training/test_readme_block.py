"""docs/report.md's summary block is what ``pkm report --quick --update-readme`` writes, and still matches a fresh run.

The staleness test regenerates the block the way the command does (every planner, every zoo folder and the
reference on both benchmark tasks, with the disturbed simulations; only the figures, which the block does
not show, are not drawn) and compares it with README's block: the same groups, rows and columns in the
same order, numbers equal to their printed precision, the wall-time column left out. When it fails, run
``pkm report --quick --update-readme`` and commit docs/report.md.
"""

import math

import pytest

pytest.importorskip("matplotlib")

import training.cli  # noqa: E402
from training.report.readme import (  # noqa: E402
    END,
    README,
    START,
    ReadmeBlockError,
    block_differences,
    read_block,
    readme_block,
    replace_block,
    update_readme,
)

BLOCK = """**Planners**

| task | method | feasible | peak effort / limit | min rigidity | time per task [s] |
|---|---|---|---|---|---|
| rotate-singular | IKR (high gain) | no | 0.4295 | 0.9904 | 1.42 |
| line-singular | a clone | no | 47.49 | 0.0002816 | 0.01 |

- **Finding** (claim): **reproduces**. line-singular: min rigidity 0.916."""


def test_replace_block_changes_only_the_text_between_the_markers(tmp_path):
    before = "# title\n\nintro line\n"
    after = "\n## next\n\ntrailing text without newline"
    readme = tmp_path / "README.md"
    readme.write_text(before + START + "\nold block\n" + END + after)
    assert update_readme("new block\n\nsecond paragraph", readme) is True
    text = readme.read_text()
    assert text == before + START + "\nnew block\n\nsecond paragraph\n" + END + after
    assert read_block(text) == "new block\n\nsecond paragraph"
    assert update_readme("new block\n\nsecond paragraph", readme) is False        # unchanged: not rewritten
    assert replace_block(text, read_block(text)) == text


@pytest.mark.parametrize("text, why", [("no markers at all\n", "found 0 start and 0 end"),
                                       (START + "\n", "found 1 start and 0 end"),
                                       (END + "\n" + START + "\n", "wrong order"),
                                       (START + "\n" + START + "\n" + END + "\n", "found 2 start"),
                                       ("a line quoting " + START + " is text\n", "found 0 start")])
def test_missing_or_broken_markers_are_an_error_and_nothing_is_written(tmp_path, text, why):
    readme = tmp_path / "README.md"
    readme.write_text(text)
    with pytest.raises(ReadmeBlockError, match=why):
        update_readme("block", readme)
    assert readme.read_text() == text
    # the command refuses before it plans anything (exit status 2, the file untouched)
    assert training.cli.main(["report", "--quick", "--out", str(tmp_path / "rep"), "--no-progress",
                              "--update-readme", str(readme)]) == 2
    assert readme.read_text() == text and not (tmp_path / "rep").exists()


def test_update_readme_refuses_a_non_default_run(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(START + "\n" + END + "\n")
    for extra in (["--methods", "fixed"], ["--no-disturbance"], []):
        quick = [] if extra == [] else ["--quick"]
        assert training.cli.main(["report", *quick, *extra, "--out", str(tmp_path / "rep"), "--no-progress",
                                  "--update-readme", str(readme)]) == 2
    assert not (tmp_path / "rep").exists()


def test_block_differences_ignore_time_and_round_off_and_catch_the_rest():
    assert block_differences(BLOCK, BLOCK) == []
    assert block_differences(BLOCK, BLOCK.replace("| 1.42 |", "| 9.99 |")) == []            # wall time
    assert block_differences(BLOCK, BLOCK.replace("0.4295", "0.4296")) == []                 # printed precision
    assert block_differences(BLOCK, BLOCK.replace("47.49", "61.2")) == []                    # near-singular row
    assert block_differences(BLOCK, BLOCK.replace("0.916.", "0.917.")) == []                 # 3 digits in prose
    tiny = BLOCK.replace("| 0.9904 |", "| 0.9904 | 2.727e-13 |").replace("| min rigidity |", "| min rigidity | err |")
    assert block_differences(tiny, tiny.replace("2.727e-13", "1.479e-12")) == []             # round-off at ~0
    assert block_differences(tiny, tiny.replace("2.727e-13", "2.1e-09"))                     # beyond ROUND_OFF
    for changed in (BLOCK.replace("0.4295", "0.45"), BLOCK.replace("| no | 0.4295", "| yes | 0.4295"),
                    BLOCK.replace("a clone", "another clone"), BLOCK.replace("**reproduces**", "**partly**"),
                    BLOCK.replace("0.0002816", "0.05"), BLOCK.replace("**Planners**", "**Learned**"),
                    BLOCK + "\n| line-singular | new | yes | 0.1 | 0.5 | 0.1 |"):
        assert block_differences(BLOCK, changed), changed


def test_readme_block_matches_a_fresh_quick_run():
    """The staleness test: README's block against the block of a fresh ``pkm report --quick`` (see module doc)."""
    import pkm_env
    from pkm_env.tasks import make_task
    from training.report.build import run_entries
    from training.report.findings import judge_findings
    from training.report.keys import BENCHMARK_TASKS
    from training.report.methods import available_methods

    robot = pkm_env.Robot()
    methods, unavailable = available_methods()
    assert not unavailable, unavailable          # CI installs every extra: every planner and policy must run
    tasks = [make_task(t, robot=robot) for t in BENCHMARK_TASKS]
    entries = run_entries(robot, methods, tasks, disturbance=True, progress=False)
    assert not [e.error for e in entries if e.error]
    findings = judge_findings({(e.method.name, e.task.task_id): e.record for e in entries})
    fresh = readme_block(entries, BENCHMARK_TASKS, findings)
    shipped = read_block(README.read_text(), str(README))
    diff = block_differences(shipped, fresh)
    assert not diff, ("docs/report.md's summary block no longer matches a fresh `pkm report --quick`; run "
                      "`pkm report --quick --update-readme` and commit README.md:\n" + "\n".join(diff[:20]))
    assert all(not math.isnan(e.record["override_rate"]) for e in entries
               if e.record["group"] in ("filter", "learned+filter"))
