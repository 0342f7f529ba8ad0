"""Names shared by the report's orchestration and its documents.

:mod:`~training.report.build` (orchestration) and :mod:`~training.report.compose` (documents) both
import them from here, so that neither imports the other.
"""

__all__ = ["BENCHMARK_TASKS", "EXTRA_KEYS"]

#: the paper's two benchmark tasks (full tables and figures in the report)
BENCHMARK_TASKS = ("rotate-singular", "line-singular")
#: extra per-motion numbers next to SCORE_KEYS (from the same Scores object)
EXTRA_KEYS = ("peak_theta_torque_ratio", "peak_zeta_force_ratio", "peak_zeta_force_N")
