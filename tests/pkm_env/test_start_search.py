"""The fast start search of random tasks against the reference grid search (tasks.branch_start), both backends."""

import numpy as np
import pytest

from pkm_env import start_search, tasks
from pkm_env.params import RobotParams

PARAMS = RobotParams.prototype()
#: finest spacing of the reference's local grids: a start "within the grid's resolution"
RESOLUTION = 2.0 * PARAMS.zeta_max / (tasks._GRID_POINTS - 1) / 3.0 ** (start_search._REFINE - 1) / 3.0
#: 110 training seeds and the 100 held-out ones
SEEDS = list(range(110)) + list(tasks.HELDOUT_SEEDS)


def assert_same_task(fast, ref):
    assert fast.seed == ref.seed and fast.duration == ref.duration
    np.testing.assert_array_equal(fast.X_start, ref.X_start)     # the same draw was accepted
    np.testing.assert_array_equal(fast.X_end, ref.X_end)
    assert fast.branch_sign == ref.branch_sign
    assert np.max(np.abs(fast.start_zeta - ref.start_zeta)) <= RESOLUTION
    assert fast.branch_bound == pytest.approx(ref.branch_bound, abs=1e-3)
    assert fast.other_branch_bound == pytest.approx(ref.other_branch_bound, abs=1e-3)


def test_fast_search_equals_the_reference_grid_search_on_210_seeds():
    exact = 0
    for seed in SEEDS:
        fast, ref = start_search.random_task(PARAMS, seed), tasks.reference_random_task(PARAMS, seed)
        assert_same_task(fast, ref)
        exact += bool(np.max(np.abs(fast.start_zeta - ref.start_zeta)) < 1e-12
                      and abs(fast.branch_bound - ref.branch_bound) < 1e-9)
    assert exact >= 0.95 * len(SEEDS)           # the same grid points: equal but for round-off


def test_make_task_random_is_the_fast_search():
    for seed in (0, 7, 10003):
        task = tasks.make_task("random", seed=seed)
        fast = start_search.random_task(PARAMS, seed)
        np.testing.assert_array_equal(task.start_zeta, fast.start_zeta)
        assert (task.branch_sign, task.branch_bound) == (fast.branch_sign, fast.branch_bound)


@pytest.mark.parametrize("task_id", ["rotate-singular", "line-singular"])
def test_batch_search_on_the_benchmark_paths(task_id):
    task = tasks.make_task(task_id)                    # built by the reference
    status, z, sign, bound, other = start_search.search_batch(PARAMS, task.X_start[None], task.X_end[None], 1e-9)
    assert status[0] == 0 and sign[0] == task.branch_sign
    assert np.max(np.abs(z[0] - task.start_zeta)) <= RESOLUTION
    assert bound[0] == pytest.approx(task.branch_bound, abs=1e-3)
    assert other[0] == pytest.approx(task.other_branch_bound, abs=1e-3)


def test_unreachable_draws_are_rejected_as_by_the_reference():
    far = np.array([[0.6, 0.6, 0.0]])              # outside the workspace for every zeta of the stroke
    with pytest.raises(tasks.UnreachableError):
        tasks.branch_start(PARAMS, tasks._path_samples(far[0], np.zeros(3)))
    status, *_ = start_search.search_batch(PARAMS, far, np.zeros((1, 3)), 0.05)
    assert status[0] == 1


def test_rows_of_a_batch_equal_one_seed_at_a_time():
    rows = start_search.random_task_rows(PARAMS, [3, 11, 10042])
    for row in rows:
        t = start_search.random_task(PARAMS, int(row[0]))
        np.testing.assert_array_equal(row[1:], [t.duration, *t.X_start, *t.X_end, *t.start_zeta, t.branch_sign,
                                                t.branch_bound, t.other_branch_bound])


@pytest.mark.skipif(start_search._nb is None, reason="numba backend disabled")
def test_numba_equals_numpy():
    rng = np.random.default_rng(5)
    n = 0
    for _ in range(12):
        xs, xe, _ = tasks.draw_random_candidate(rng)
        st_np, z_np, s_np, b_np, o_np = start_search._search_numpy(PARAMS, xs, xe, 0.05)
        st, z, s, b, o = start_search.search_batch(PARAMS, xs[None], xe[None], 0.05)
        assert st[0] == st_np
        if st_np == 0:
            n += 1
            assert s[0] == s_np
            np.testing.assert_allclose(z[0], z_np, atol=1e-12)
            assert (b[0], o[0]) == pytest.approx((b_np, o_np), abs=1e-9)
    assert n >= 8


@pytest.mark.parametrize("changes", [{"l2": 0.2, "zeta_max": 0.25}, {"sigma": (1, -1, 1)}])
def test_other_geometries_equal_the_reference(changes):
    params = PARAMS.replace(**changes)
    for seed in range(8):
        fast, ref = start_search.random_task(params, seed), tasks.reference_random_task(params, seed)
        assert_same_task(fast, ref)
