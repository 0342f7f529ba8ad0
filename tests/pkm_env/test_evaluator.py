"""The evaluator (issue 11): numpy backend against independent computations, numba backend against numpy."""

import functools
import importlib
import os
import sys

import numpy as np
import pytest

import pkm_env
import pkm_env.envs._reward
from pkm_env import evaluator as ev
from pkm_env.evaluator import cache
from pkm_env.params import RobotParams

PRESETS = ["prototype", "with_friction"]


def random_states(robot, n, seed):
    """Random reachable, well-conditioned states (kappa_inv > 0.05, |sin(beta - theta)| > 0.05: away from
    the singularities, where the two formulations differ by the condition number times the round-off)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform([-0.12, -0.12, -1.0], [0.12, 0.12, 1.0], (n, 3))
    zeta = rng.uniform(-0.25, 0.25, (n, 3))
    Xd, Xdd, zd, zdd = (rng.normal(size=(n, 3)) * s for s in (0.3, 3.0, 0.1, 1.0))
    ok = robot.is_reachable(X, zeta)
    X, Xd, Xdd, zeta, zd, zdd = (a[ok] for a in (X, Xd, Xdd, zeta, zd, zdd))
    theta, beta = robot.inverse_kinematics(X, zeta)
    good = (robot.rigidity(X, zeta) > 0.05) & (np.min(np.abs(np.sin(beta - theta)), axis=-1) > 0.05)
    return tuple(a[good] for a in (X, Xd, Xdd, zeta, zd, zdd))


@pytest.mark.parametrize("preset", PRESETS)
def test_numpy_backend_matches_the_full_coordinate_model(preset):
    """Efforts against eq. (18) solved literally in full coordinates; kappa, det against SVD and LU."""
    robot = pkm_env.Robot(preset)
    p = robot.params
    X, Xd, Xdd, zeta, zd, zdd = random_states(robot, 600, 1)
    assert len(X) > 200
    e = ev.evaluate(p, X, Xd, Xdd, zeta, zd, zdd, matrices=True)
    q, qd, qdd = robot.full_coordinates(X, Xd, Xdd, zeta, zd, zdd)
    ref, _ = robot.inverse_dynamics_q(q, qd, qdd)
    scale = np.abs(ref) + 1e-3 * p.effort_limit_array
    assert np.max(np.abs(e.efforts - ref) / scale) < 1e-9
    A_hat = e.A @ np.diag([1, 1, 1 / p.h])
    sv = np.linalg.svd(A_hat, compute_uv=False)
    np.testing.assert_allclose(e.kappa, sv[:, -1] / sv[:, 0], atol=1e-12)
    np.testing.assert_allclose(e.det * p.l3**3, np.linalg.det(A_hat), rtol=1e-10)
    np.testing.assert_allclose(e.B, robot.velocity_matrices(X, zeta)[1], atol=1e-15)
    assert np.all(e.reachable)
    np.testing.assert_allclose(e.margin, robot.reachability_margin(X, zeta), atol=1e-15)


def test_numpy_backend_marks_unreachable_and_singular_samples():
    p = RobotParams.with_friction()
    X = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]])
    e = ev.evaluate(p, X, 0.0, 0.0, np.zeros(3), 0.0, 0.0)
    assert e.reachable.tolist() == [True, False]
    assert np.all(np.isnan(e.efforts[1])) and np.isnan(e.kappa[1]) and np.isnan(e.det[1])
    assert np.all(np.isfinite(e.efforts[0])) and e.margin[1].min() < 0 <= e.margin[0].min()
    k, s = ev.rigidity_sign(p, X, np.zeros(3))
    assert k[1] == 0 and s[1] == 0 and k[0] == pytest.approx(e.kappa[0], abs=1e-15)


@functools.cache
def _numba_kernel():
    """The kernel that runs the numba per-sample function over a batch (compiled once per process)."""
    from numba import njit

    from pkm_env.evaluator.numba_backend import sample, unpack_robot

    @njit
    def run(kv, X, Xd, Xdd, z, zd, zdd, out):
        kc = unpack_robot(kv)
        for i in range(X.shape[0]):
            (reach, kap, det, sing, e0, e1, e2, e3, e4, e5, t0, t1, t2, q0, q1, q2) = sample(
                kc, X[i, 0], X[i, 1], np.cos(X[i, 2]), np.sin(X[i, 2]), Xd[i, 0], Xd[i, 1], Xd[i, 2],
                Xdd[i, 0], Xdd[i, 1], Xdd[i, 2], z[i, 0], z[i, 1], z[i, 2], zd[i, 0], zd[i, 1], zd[i, 2],
                zdd[i, 0], zdd[i, 1], zdd[i, 2])
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = 1.0 if reach else 0.0, kap, det, 1.0 if sing else 0.0
            out[i, 4], out[i, 5], out[i, 6], out[i, 7], out[i, 8], out[i, 9] = e0, e1, e2, e3, e4, e5
            out[i, 10], out[i, 11], out[i, 12], out[i, 13], out[i, 14], out[i, 15] = t0, t1, t2, q0, q1, q2

    return run


def _numba_samples(kc, X, Xd, Xdd, zeta, zd, zdd):
    """The numba per-sample function over a batch: (n, 16) reach, kappa, det, singular, efforts, theta_dot, d^2."""
    out = np.empty((len(X), 16))
    _numba_kernel()(np.array(kc), X, Xd, Xdd, zeta, zd, zdd, out)
    return out


@pytest.mark.parametrize("preset", PRESETS)
def test_numba_backend_equals_numpy_backend(preset):
    """The compiled per-sample function against the numpy backend on random states, to 1e-12."""
    pytest.importorskip("numba")
    robot = pkm_env.Robot(preset)
    p = robot.params
    X, Xd, Xdd, zeta, zd, zdd = random_states(robot, 2000, 2)
    ref = ev.evaluate(p, X, Xd, Xdd, zeta, zd, zdd)
    got = _numba_samples(ev.robot_constants(p), X, Xd, Xdd, zeta, zd, zdd)
    assert np.all(got[:, 0] == 1.0) and np.all(got[:, 3] == 0.0)       # reachable, not singular
    # relative to the sample's largest effort (a 500 N force makes ~100 N m lever terms in every torque)
    scale = np.abs(ref.efforts).max(-1, keepdims=True) + 1e-3 * p.effort_limit_array
    assert np.max(np.abs(got[:, 4:10] - ref.efforts) / scale) < 1e-12
    np.testing.assert_allclose(got[:, 1], ref.kappa, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 2], ref.det, rtol=1e-12)
    np.testing.assert_allclose(got[:, 10:13], ref.theta_dot, rtol=1e-12, atol=1e-12)
    d = np.sqrt(got[:, 13:16])
    np.testing.assert_allclose(np.minimum(d - abs(p.l2 - p.l3), p.l2 + p.l3 - d), ref.margin, rtol=0, atol=1e-14)
    if preset == "with_friction":       # the friction is in both
        assert np.max(np.abs(robot.params.friction_coulomb)) > 0


def test_numba_backend_flags_unreachable():
    pytest.importorskip("numba")
    p = RobotParams.prototype()
    X = np.array([[0.6, 0.0, 0.0], [0.0, 0.0, 0.0]])
    z = np.zeros((2, 3))
    got = _numba_samples(ev.robot_constants(p), X, z, z, z, z, z)
    assert got[:, 0].tolist() == [0.0, 1.0]


def test_constants_unpacker_rebuilds_the_named_tuple():
    pytest.importorskip("numba")
    from numba import njit

    from pkm_env.envs import _numba_step, _reward
    from pkm_env.evaluator.numba_backend import unpack_robot

    kc = ev.robot_constants(RobotParams.with_friction())
    assert njit(lambda v: unpack_robot(v))(np.array(kc)) == kc
    sc = _reward.step_constants(0.01, 0.17, 0.15, 10.0, {k: float(i) for i, k in
                                                         enumerate(pkm_env.envs._core.DEFAULT_REWARD_WEIGHTS)})
    assert njit(lambda v: _numba_step.unpack_step(v))(np.array(sc)) == sc
    p = RobotParams()
    assert ev.robot_constants(p).c_zt == p.mass_constants["c_zt"] == p.m2 * p.s2 + p.m3 * p.l2


def test_one_reward_function_serves_both_backends():
    pytest.importorskip("numba")
    from pkm_env.envs import _numba_step, _reward

    assert _numba_step.reward_nb.py_func is _reward.reward_terms
    rng = np.random.default_rng(3)
    sc = _reward.step_constants(0.01, 0.17, 0.15, 10.0, dict(pkm_env.envs._core.DEFAULT_REWARD_WEIGHTS) |
                                {"min_rigidity": 3.0, "reach_margin": 2.0})
    args = [rng.uniform(0, 1, 50), rng.uniform(0, 3, 50), rng.uniform(0.5, 1.3, 50), rng.uniform(0.5, 1.3, 50),
            rng.uniform(0, 1, 50), (rng.uniform(size=50) < 0.3).astype(float), rng.uniform(0, 0.2, 50),
            rng.uniform(-0.02, 0.03, 50)]
    ref = _reward.reward_terms(sc, *args)
    for i in range(50):
        got = _numba_step.reward_nb(sc, *(a[i] for a in args))
        np.testing.assert_allclose(got, [r[i] for r in ref], rtol=1e-14, atol=1e-15)


def test_cache_guard_clears_a_stale_cache(tmp_path, monkeypatch):
    """A kernel module's numba cache is dropped when the evaluator's sources hash differently."""
    pytest.importorskip("numba")
    (tmp_path / "guarded_kernel.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("guarded_kernel")
    try:
        assert mod.f(1.0) == 2.0
        index = cache._index_path(mod.f)
        assert index is not None and index.is_file()
        assert cache.guard("guarded_kernel", [mod.f])                # no stamp yet: cleared, stamped
        assert not index.is_file()
        assert not cache.guard("guarded_kernel", [mod.f])            # same sources: kept
        stamp = index.parent / "guarded_kernel.evaluator-stamp"
        assert stamp.read_text() == __import__("hashlib").sha256(cache.evaluator_source_hash().encode()).hexdigest()
        stamp.write_text("an older evaluator")
        index.write_text("stale")
        assert cache.guard("guarded_kernel", [mod.f])                # the evaluator changed: cleared
        assert not index.is_file()
    finally:
        sys.modules.pop("guarded_kernel", None)


@pytest.mark.parametrize("preset", PRESETS)
def test_env_step_backends_agree_on_random_states(preset):
    """The env step (numba) against its numpy stages, vector env of random tasks, friction on and off."""
    pytest.importorskip("numba")
    from pkm_env.envs import Redundant3PRRRVectorEnv, numba_available

    if not numba_available():
        pytest.skip("numba backend disabled (PKM_ENV_BACKEND=numpy)")
    kw = dict(task="random", task_pool=6, robot_params=RobotParams.preset(preset))
    envs = [Redundant3PRRRVectorEnv(12, **kw) for _ in range(2)]
    envs[1]._core.backend = "numpy"
    for e in envs:
        e.reset(seed=11)
    rng = np.random.default_rng(4)
    for _ in range(60):
        a = np.clip(rng.normal(size=(12, 3)) * 0.5, -1.2, 1.2)
        r = [e.step(a) for e in envs]
        np.testing.assert_allclose(r[0][1], r[1][1], rtol=1e-10, atol=1e-10)
        for key in ("peak_effort_ratio", "min_rigidity", "cost"):
            np.testing.assert_allclose(r[0][4][key], r[1][4][key], rtol=1e-10, atol=1e-10, err_msg=key)
        np.testing.assert_array_equal(r[0][2], r[1][2])
    c0, c1 = envs[0]._core, envs[1]._core
    np.testing.assert_allclose(c0.kappa, c1.kappa, atol=1e-12)
    np.testing.assert_allclose(c0.margin, c1.margin, atol=1e-14)


def test_every_kernel_module_that_inlines_the_evaluator_is_guarded():
    """The env step, the observation, the vector env's resets, the acceleration interval and the shield
    stamp their numba cache with the evaluator's sources."""
    pytest.importorskip("numba")
    from baselines import _shield_nb
    from pkm_env.envs import _numba_obs, _numba_step, _numba_vector
    from pkm_env.evaluator import interval_nb

    for mod, fn in ((_numba_step, _numba_step.step_nb), (_numba_obs, _numba_obs.observation_nb),
                    (_numba_vector, _numba_vector.reset_rows_nb), (interval_nb, interval_nb.interval_nb),
                    (_shield_nb, _shield_nb.filter_nb)):
        index = cache._index_path(fn)
        if index is None or not os.access(index.parent, os.W_OK):
            pytest.skip("numba's cache directory is not writable here")
        stamp = index.parent / f"{mod.__name__.rsplit('.', 1)[-1]}.evaluator-stamp"
        assert stamp.is_file(), mod.__name__
        depends = ([pkm_env.envs._reward.__file__] if mod in (_numba_step, _numba_obs) else [])
        depends += [pkm_env.limits.__file__] if mod in (_numba_step, _numba_vector) else []   # the tolerances
        assert not cache.guard(mod.__name__.rsplit(".", 1)[-1], [fn], depends=depends), mod.__name__
