"""Shared helpers of the tests that check the figures of the docs against the files they quote."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: the page of every method's figures (the README's first screen has the generated leaderboard only)
RESULTS = ROOT / "docs" / "results.md"


def results_paragraph(opening: str, path=RESULTS) -> str:
    """The paragraph of ``path`` (docs/results.md) that starts with ``opening``, to the next blank line, on one line."""
    text = Path(path).read_text()
    start = text.index(opening)
    return text[start:text.index("\n\n", start)].replace("\n", " ")
