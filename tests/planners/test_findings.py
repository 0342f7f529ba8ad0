"""The paper's three findings (section 5) on both benchmark tasks with the default robot, with margins.

See docs/planners.md for the table these assertions summarise. The findings are about the paper's methods,
so they judge each planner's own motion (``PlanResult.native``, before it becomes env actions: the env's
velocity command cannot exceed the speed limit that the high-gain IKR exceeds).
"""

import functools

import pytest

from pkm_env.scores import score_motion

BENCH = ["rotate-singular", "line-singular"]


@pytest.fixture
def scored(native_plan):
    @functools.lru_cache(maxsize=None)
    def get(name, task_id, disturbance=False):
        robot, task, res = native_plan(name, task_id)
        return score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=disturbance)
    return get


@pytest.mark.parametrize("task_id", BENCH)
def test_truncated_keeps_efforts_feasible_but_loses_rigidity(scored, task_id):
    s = scored("truncated", task_id)
    assert s.feasible and s.peak_effort_ratio < 0.5
    for other in ("ikr", "ddp", "ddp-effort"):
        assert s.min_rigidity < scored(other, task_id).min_rigidity - 0.2


@pytest.mark.parametrize("task_id", BENCH)
def test_high_gain_ikr_keeps_rigidity(scored, task_id):
    s = scored("ikr", task_id)
    assert s.min_rigidity > 0.9 and not s.singularity_crossing


def test_high_gain_ikr_exceeds_zeta_force_limit_on_line_singular(scored):
    s = scored("ikr", "line-singular")
    assert s.peak_effort_ratio > 2.0                      # the paper: ~1000 N against 500 N
    assert s.effort_ratio[:, 3:].max() == s.peak_effort_ratio   # it is a zeta force


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="does not reproduce on rotate-singular: the optimum of phi moves smoothly "
                   "along zeta = c(1, 1, 1), the high-gain IKR needs only ~215 N (it exceeds the speed limit "
                   "instead, 0.24 m/s); see docs/planners.md")
def test_high_gain_ikr_exceeds_zeta_force_limit_on_rotate_singular(scored):
    assert scored("ikr", "rotate-singular").peak_effort_ratio > 1.0


def test_high_gain_ikr_exceeds_speed_limit_on_rotate_singular(scored):
    s = scored("ikr", "rotate-singular")
    assert not s.speed_ok and s.joint_speed_ratio[:, 3:].max() > 1.2


@pytest.mark.parametrize("task_id", BENCH)
def test_global_optimisation_keeps_both(scored, task_id):
    """DDP (the paper's cost): rigidity of the reference and efforts within the limits.

    Not 'feasible' in the sense of SPEC 6: it exceeds the zeta speed limit on both tasks (asserted).
    """
    s, ref = scored("ddp", task_id), scored("ikr", task_id)
    assert not s.speed_ok
    assert s.min_rigidity > ref.min_rigidity - 0.02
    assert s.peak_effort_ratio < 0.95 * max(1.0, ref.peak_effort_ratio) and s.peak_effort_ratio <= 1.0
    assert not s.singularity_crossing


@pytest.mark.parametrize("task_id", BENCH)
def test_effort_aware_ddp_is_feasible_and_rigid(scored, task_id):
    s = scored("ddp-effort", task_id)
    assert s.feasible and s.min_rigidity > 0.6


def test_truncated_fails_under_the_disturbance_on_line_singular(scored):
    pytest.importorskip("pkm_env.disturbance")
    tr = scored("truncated", "line-singular", True).as_dict()
    best = scored("ddp-effort", "line-singular", True).as_dict()
    assert tr["disturbed_final_error_mm"] > 10.0 * best["disturbed_final_error_mm"]   # inf: reaches a singularity
    assert best["disturbed_max_error_mm"] < 2.0


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="does not reproduce on rotate-singular: the truncated plan keeps "
                   "kappa_inv >= 0.707 and its final orientation error (0.34 deg) is smaller than that of the "
                   "rigid plans (~1.9 deg); see docs/planners.md")
def test_truncated_fails_under_the_disturbance_on_rotate_singular(scored):
    pytest.importorskip("pkm_env.disturbance")
    tr = scored("truncated", "rotate-singular", True).as_dict()
    best = scored("ddp-effort", "rotate-singular", True).as_dict()
    assert tr["disturbed_final_error_deg"] > 2.0 * best["disturbed_final_error_deg"]
