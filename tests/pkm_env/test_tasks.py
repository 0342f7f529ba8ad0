import numpy as np
import pytest

import pkm_env
from pkm_env.errors import InvalidInputError
from pkm_env.tasks import HELDOUT_SEEDS, TASK_IDS, make_task, rigidity_grid

BENCH = ["rotate-singular", "line-singular"]


def test_ids_and_errors():
    assert TASK_IDS == ("rotate-singular", "line-singular", "random")
    assert list(HELDOUT_SEEDS) == list(range(10000, 10100))
    with pytest.raises(InvalidInputError, match="rotate-singular, line-singular, random"):
        make_task("nope")
    with pytest.raises(InvalidInputError, match="seed"):
        make_task("random")
    with pytest.raises(InvalidInputError, match="seed"):
        make_task("random", seed=-3)


def test_benchmark_paths_match_spec():
    r = make_task("rotate-singular")
    np.testing.assert_allclose(r.X_start, [0, 0, np.deg2rad(-20)])
    np.testing.assert_allclose(r.X_end, [0, 0, np.deg2rad(-60)])
    line = make_task("line-singular")
    np.testing.assert_allclose(line.X_start, [-0.15, 0, np.deg2rad(-40)])
    np.testing.assert_allclose(line.X_end, [0.15, 0, np.deg2rad(-40)])
    assert r.duration == line.duration == 1.5
    X, _, _ = r.pose(0.75)
    np.testing.assert_allclose(X, [0, 0, np.deg2rad(-40)], atol=1e-12)   # mid-point of a symmetric quintic


@pytest.mark.parametrize("task_id", BENCH)
def test_pose_derivatives_by_finite_differences(task_id):
    task = make_task(task_id)
    t = np.linspace(0.01, task.duration - 0.01, 37)
    h = 1e-5
    X, Xd, Xdd = task.pose(t)
    Xp, Xdp, _ = task.pose(t + h)
    Xm, Xdm, _ = task.pose(t - h)
    np.testing.assert_allclose(Xd, (Xp - Xm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(Xdd, (Xdp - Xdm) / (2 * h), atol=1e-6)
    # rest to rest, clipped outside [0, T]
    for tt in (0.0, task.duration, -1.0, task.duration + 1.0):
        _, v, a = task.pose(tt)
        np.testing.assert_allclose(v, 0, atol=1e-15)
        np.testing.assert_allclose(a, 0, atol=1e-12)
    np.testing.assert_allclose(task.pose(-1.0)[0], task.X_start)
    np.testing.assert_allclose(task.pose(task.duration + 5)[0], task.X_end)


def test_sample_times():
    task = make_task("rotate-singular")
    t = task.sample_times()
    assert t.shape == (1501,) and t[0] == 0 and t[-1] == task.duration
    assert np.max(np.diff(t)) <= 1e-3 + 1e-15
    rnd = make_task("random", seed=7)
    t = rnd.sample_times(dt=1e-3)
    assert t[-1] == pytest.approx(rnd.duration) and np.max(np.diff(t)) <= 1e-3 + 1e-12
    with pytest.raises(InvalidInputError, match="dt"):
        task.sample_times(dt=0.0)


def test_pose_broadcasts():
    task = make_task("line-singular")
    t = np.linspace(0, 1.5, 12).reshape(3, 4)
    X, Xd, Xdd = task.pose(t)
    assert X.shape == Xd.shape == Xdd.shape == (3, 4, 3)
    np.testing.assert_allclose(X[1, 2], task.pose(t[1, 2])[0])


def test_rigidity_grid_matches_model(robot, rng):
    X = np.c_[rng.uniform(-0.15, 0.15, (30, 2)), rng.uniform(-1.0, 1.0, 30)]
    Z = rng.uniform(-0.3, 0.3, (50, 3))
    k, s = rigidity_grid(robot.params, X, Z)
    XX, ZZ = np.broadcast_arrays(X[:, None], Z[None])
    ok = robot.is_reachable(XX, ZZ)
    assert 0.2 < ok.mean() < 1.0
    A_hat = robot.velocity_matrices(XX[ok], ZZ[ok])[0] @ np.diag([1, 1, 1 / robot.params.h])   # independent: SVD
    sv = np.linalg.svd(A_hat, compute_uv=False)
    np.testing.assert_allclose(k[ok], sv[:, -1] / sv[:, 0], atol=1e-12)
    np.testing.assert_array_equal(s[ok], np.sign(np.linalg.det(A_hat)))
    assert np.all(k[~ok] == 0) and np.all(s[~ok] == 0)


def _branch_bounds_by_sampling(robot, task, rng, n=6000):
    """Independent estimate: random zeta, the model's own rigidity and det, min over the path of the best."""
    s = np.linspace(0, 1, 16)[:, None]
    Xp = task.X_start + s * (task.X_end - task.X_start)
    Z = rng.uniform(-robot.params.zeta_max, robot.params.zeta_max, (n, 3))
    bounds = {}
    best = {1: np.zeros(len(Xp)), -1: np.zeros(len(Xp))}
    for i, X in enumerate(Xp):
        ok = robot.is_reachable(X, Z)
        k = robot.rigidity(X, Z[ok])
        sg = np.sign(robot.det_A_hat(X, Z[ok]))
        for b in (1, -1):
            best[b][i] = k[sg == b].max() if np.any(sg == b) else 0.0
    for b in (1, -1):
        bounds[b] = best[b].min()
    return bounds


@pytest.mark.parametrize("task_id", BENCH)
def test_start_zeta_is_branch_aware(robot, rng, task_id):
    task = make_task(task_id, robot=robot)
    assert np.all(np.abs(task.start_zeta) <= robot.params.zeta_max)
    assert np.sign(robot.det_A_hat(task.X_start, task.start_zeta)) == task.branch_sign
    bounds = _branch_bounds_by_sampling(robot, task, rng)
    # the chosen branch is the one with the larger path-wise bound, by an independent sampling
    assert bounds[task.branch_sign] > bounds[-task.branch_sign] + 0.2
    assert task.branch_bound == pytest.approx(bounds[task.branch_sign], abs=0.08)
    # the start is (near) the most rigid zeta at X(0) on that branch
    Z = rng.uniform(-0.3, 0.3, (20000, 3))
    ok = robot.is_reachable(task.X_start, Z)
    k = robot.rigidity(task.X_start, Z[ok])
    sg = np.sign(robot.det_A_hat(task.X_start, Z[ok]))
    assert robot.rigidity(task.X_start, task.start_zeta) >= k[sg == task.branch_sign].max() - 1e-3


def test_rotate_singular_branches(robot):
    """SPEC section 5: one branch keeps at most ~0.49 along rotate-singular, the other ~0.94."""
    task = make_task("rotate-singular", robot=robot)
    assert task.other_branch_bound < 0.55
    assert task.branch_bound > 0.85


def test_random_tasks_are_seeded_and_reachable(robot):
    a, b = make_task("random", seed=11), make_task("random", seed=11)
    np.testing.assert_array_equal(a.X_start, b.X_start)
    c = make_task("random", seed=12)
    assert not np.allclose(a.X_start, c.X_start)
    for seed in (0, 1, 2, 10000, 10099):
        task = make_task("random", seed=seed)
        assert 1.0 <= task.duration <= 3.0
        for X in (task.X_start, task.X_end):
            assert np.all(np.abs(X[:2]) <= 0.15) and abs(X[2]) <= np.deg2rad(60)
        t = np.linspace(0, task.duration, 21)
        X, _, _ = task.pose(t)
        # for each pose of the path some zeta within the stroke reaches it (checked with the model)
        Z = np.random.default_rng(seed).uniform(-0.3, 0.3, (4000, 3))
        assert all(robot.is_reachable(x, Z).any() for x in X)
        assert robot.is_reachable(task.X_start, task.start_zeta)


def test_task_for_other_robot():
    params = pkm_env.RobotParams(zeta_max=0.2)
    task = make_task("rotate-singular", robot=pkm_env.Robot(params))
    assert np.all(np.abs(task.start_zeta) <= 0.2)
    with pytest.raises(InvalidInputError, match="robot"):
        make_task("rotate-singular", robot="prototype")
