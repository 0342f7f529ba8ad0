"""Pytest plugin: with ``CI`` set (``CI=true``, as CI services and ``.ci/run`` do), a skip is a failure.

``.ci/run`` installs every extra (``dev, train, data, crosscheck, report, fast, bench``), so a test that
skips there (``pytest.importorskip``, ``skipif`` on a missing module, ``pytest.skip``) means a dependency
did not install or does not import, and the run must not pass by skipping it. Skips during collection
(a module-level ``importorskip``) fail the same way. Expected failures (``xfail``) are not skips and are
left alone. Without ``CI`` (or with ``CI=false``/``0``/empty) skips stay skips, for a partial install.
"""

from __future__ import annotations

import os

import pytest

__all__ = ["ci_strict"]


def ci_strict() -> bool:
    """True when the environment variable ``CI`` is set to something other than ``""``, ``0``, ``false``, ``no``."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _reason(longrepr) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:     # (path, line, "Skipped: reason")
        return f"{longrepr[0]}:{longrepr[1]}: {longrepr[2]}"
    return str(longrepr)


def _message(reason: str) -> str:
    return (f"skipped under CI=true, which installs every extra, so this is a failure: {reason} "
            "(install the extra named above, or run without CI set to allow skips)")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A skipped test phase (setup or call) becomes a failed one under CI."""
    outcome = yield
    report = outcome.get_result()
    if ci_strict() and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = _message(_reason(report.longrepr))


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A module skipped at collection (``pytest.importorskip`` at its top) becomes a collection error under CI."""
    outcome = yield
    report = outcome.get_result()
    if ci_strict() and report.skipped:
        report.outcome = "failed"
        report.longrepr = _message(_reason(report.longrepr))
