"""The comparison report (``pkm report``): every method on every task, scored once, written as a folder.

>>> from training.report import build_report
>>> result = build_report("report", quick=True)      # doctest: +SKIP
>>> sorted(result.files)[:2]                          # doctest: +SKIP

See :mod:`training.report.build` (orchestration, overwrite rule), :mod:`training.report.methods` (the
planners, shipped policies and the constant-zeta reference), :mod:`training.report.figures`,
:mod:`training.report.findings` (the paper's three findings) and ``docs/report.md``.
"""

from .build import BENCHMARK_TASKS, MARKER, ReportOutputError, ReportResult, build_report

__all__ = ["build_report", "ReportResult", "ReportOutputError", "MARKER", "BENCHMARK_TASKS"]
