"""The report's summary block: written by ``pkm report --quick --update-readme``, checked against a fresh run.

The block sits between :data:`START` and :data:`END` in ``docs/report.md`` (:data:`README`, the name kept).
:func:`readme_block` renders it from a report's entries and findings (the summary tables in their groups, then
the findings); :func:`replace_block` puts it in place (only between the markers: every other byte of the file
stays); :func:`block_differences` compares two blocks the way ``tests/training/test_readme_block.py`` does:
the same groups, rows and columns in the same order, equal text, numbers equal to their printed precision, the
time column (wall clock) and the numbers of the prose lines (the machine's load when written) left out, and
rows of near-singular motions (peak effort > 2 x the limit, where round-off in the actions moves the numbers)
compared on feasibility and rigidity only.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from pkm_env.errors import InvalidInputError

from .compose import TIME_COLUMN, summary_blocks
from .document import Bullets, Paragraph, to_markdown

__all__ = ["START", "END", "ReadmeBlockError", "readme_block", "replace_block", "read_block", "update_readme",
           "block_differences", "README"]

#: the markers around the block (each on a line of its own)
START = "<!-- report-summary:start -->"
END = "<!-- report-summary:end -->"
#: the file that holds the block: docs/report.md (the README's first screen keeps the leaderboard instead)
README = Path(__file__).resolve().parents[2] / "docs" / "report.md"
#: a row whose peak effort / limit is above this is near-singular: only feasibility and rigidity compared
ILL_CONDITIONED_PEAK = 2.0
#: numbers closer than this (in their printed unit) are equal: the disturbed final errors of exact plans
#: are round-off, ~1e-13 mm, and differ by several times between CPUs (seen: 2.7e-13 vs 1.5e-12 mm)
ROUND_OFF = 1e-9


class ReadmeBlockError(InvalidInputError):
    """The README lacks the block's markers (or has them more than once, or in the wrong order)."""


def readme_block(entries, task_ids, findings, *, command: str = "pkm report --quick --update-readme") -> str:
    """The block's Markdown (without the markers): intro line, the grouped summary tables, the findings."""
    intro = (f"<!-- written by `{command}`: do not edit by hand; tests/training/test_readme_block.py fails when "
             "it no longer matches a fresh run -->")
    note = Paragraph(
        "Summary of `pkm report --quick`, in separate groups: planners; learned policies (a network alone); "
        "a model-based filter alone (nothing learned); learned + filter (a network behind a model-based "
        "filter), each filtered row with its override rate (the share of control steps where the filter's "
        "command replaced the network's). Time per task: seconds of wall time on the machine that ran it, "
        "planning for a planner, all `predict` calls plus `reset` for a policy (the only column that varies "
        f"between runs; {_machine()}).")
    blocks = [note] + summary_blocks(entries, task_ids)
    blocks += [Paragraph("Findings (from the same run):"), Bullets(tuple(f.sentence() for f in findings))]
    return intro + "\n\n" + to_markdown(blocks)


def _machine() -> str:
    """The load the times were measured under: ``load average 1.2 on 2 usable CPUs when written``."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        load = f"load average {os.getloadavg()[0]:.1f}"
    except OSError:                     # pragma: no cover - no load average on this platform
        load = "load unknown"
    return f"{load} on {cpus} usable CPUs when written"


def _spans(text: str, source: str, start: str, end: str):
    # a marker is a line of its own (a marker quoted inside a line, e.g. in the docs' option table, is text)
    starts = [m.start() for m in re.finditer(rf"^{re.escape(start)}[ \t]*$", text, flags=re.M)]
    ends = [m.start() for m in re.finditer(rf"^{re.escape(end)}[ \t]*$", text, flags=re.M)]
    if len(starts) != 1 or len(ends) != 1 or starts[0] > ends[0]:
        raise ReadmeBlockError(
            f"{source}: needs exactly one line {start!r} followed later by one line {end!r} around the "
            f"generated block; found {len(starts)} start and {len(ends)} end marker(s)"
            + (" in the wrong order" if len(starts) == len(ends) == 1 else "")
            + "; add them where the block belongs (nothing outside them is ever changed)")
    return starts[0] + len(start), ends[0]


def read_block(text: str, source: str = "README", *, start: str = START, end: str = END) -> str:
    """The text between the markers (stripped of the newlines next to them); ReadmeBlockError without them.

    ``start``/``end``: the markers (default the README summary's; ``training.test_set`` passes its own).
    """
    a, b = _spans(text, source, start, end)
    return text[a:b].strip("\n")


def replace_block(text: str, block: str, source: str = "README", *, start: str = START, end: str = END) -> str:
    """``text`` with everything between the markers replaced by ``block`` (one newline each side)."""
    a, b = _spans(text, source, start, end)
    return text[:a] + "\n" + block.strip("\n") + "\n" + text[b:]


def update_readme(block: str, path=None) -> bool:
    """Write ``block`` between the markers of the README at ``path`` (default :data:`README`).

    Returns True if the file changed. Raises ReadmeBlockError (before writing anything) if the markers
    are missing, repeated or out of order, and InvalidInputError if the file does not exist.
    """
    p = Path(path) if path is not None else README
    if not p.is_file():
        raise InvalidInputError(f"--update-readme: {str(p)!r} is not a file")
    old = p.read_text()
    new = replace_block(old, block, source=str(p))
    if new == old:
        return False
    p.write_text(new)
    return True


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|inf|n/a")


def _cells(line: str):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _close(a: str, b: str, rel: float) -> bool:
    """Two printed numbers equal to their printed precision (``rel``), or the same text."""
    if a == b:
        return True
    try:
        x, y = float(a.rstrip(" %")), float(b.rstrip(" %"))
    except ValueError:
        return False
    if math.isinf(x) or math.isinf(y) or math.isnan(x) or math.isnan(y):
        return False
    return abs(x - y) <= rel * max(abs(x), abs(y)) + ROUND_OFF or (a.endswith("%") and abs(x - y) <= 0.11)


def _close_text(a: str, b: str, rel: float) -> bool:
    """Sentences equal apart from numbers, which agree to ``rel``."""
    na, nb = _NUMBER.findall(a), _NUMBER.findall(b)
    return (_NUMBER.sub("#", a) == _NUMBER.sub("#", b) and len(na) == len(nb)
            and all(_close(x, y, rel) for x, y in zip(na, nb)))


def _float(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return math.nan


def block_differences(old: str, new: str, *, rel: float = 2e-3, sentence_rel: float = 2e-2) -> list[str]:
    """What differs between two blocks (empty when they match); see the module docstring.

    ``rel``: relative tolerance of table numbers (printed with 4 significant digits); ``sentence_rel``: of
    the numbers in the findings' sentences (3 significant digits).
    """
    out = []
    a, b = [x for x in old.strip().splitlines() if x.strip()], [x for x in new.strip().splitlines() if x.strip()]
    if len(a) != len(b):
        out.append(f"{len(a)} non-empty lines in the README block, {len(b)} in a fresh run")
    header, time_col, peak_col, keep = None, None, None, None
    for i, (x, y) in enumerate(zip(a, b)):
        if x.startswith("|") and y.startswith("|"):
            cx, cy = _cells(x), _cells(y)
            if set(cx[0]) <= set("-: ") or set(cx[0]) <= set("-"):
                continue                                       # the |---| separator line
            if cx[0] == "task":                                # a table's header
                header = cx
                if cx != cy:
                    out.append(f"line {i + 1}: header {cx} != {cy}")
                time_col = cx.index(TIME_COLUMN) if TIME_COLUMN in cx else None
                peak_col = cx.index("peak effort / limit") if "peak effort / limit" in cx else None
                keep = {cx.index(k) for k in ("task", "method", "feasible", "min rigidity") if k in cx}
                continue
            if len(cx) != len(cy) or cx[:2] != cy[:2]:
                out.append(f"line {i + 1}: row {cx[:2]} != {cy[:2]}")
                continue
            ill = peak_col is not None and (_float(cx[peak_col]) > ILL_CONDITIONED_PEAK
                                            or _float(cy[peak_col]) > ILL_CONDITIONED_PEAK)
            for j, (u, v) in enumerate(zip(cx, cy)):
                if j == time_col or (ill and j not in keep):
                    continue
                tol = 1e-2 if ill else rel
                if not _close(u, v, tol) and not (ill and abs(_float(u) - _float(v)) <= 1e-2):
                    name = header[j] if header and j < len(header) else j
                    out.append(f"line {i + 1}: {cx[0]} / {cx[1]}: {name} {u} != {v}")
        elif x.startswith("- ") and y.startswith("- "):
            if not _close_text(x, y, sentence_rel):
                out.append(f"line {i + 1}: finding differs:\n  README: {x[:200]}\n  fresh:  {y[:200]}")
        elif _NUMBER.sub("#", x) != _NUMBER.sub("#", y):      # prose: the same words (its numbers: the load)
            out.append(f"line {i + 1}: {x[:120]!r} != {y[:120]!r}")
    return out
