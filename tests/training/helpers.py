"""Shared helpers of the tests that check README.md's figures against the files they quote."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def readme_paragraph(opening: str) -> str:
    """README.md's paragraph that starts with ``opening``, up to the next blank line, on one line."""
    text = (ROOT / "README.md").read_text()
    start = text.index(opening)
    return text[start:text.index("\n\n", start)].replace("\n", " ")
