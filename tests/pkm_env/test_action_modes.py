"""``action_mode="acceleration"``: the admissible interval against independent computations, the env."""

import inspect
import pathlib
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pkm_env
from pkm_env.envs import ENV_ID
from pkm_env.envs import action_modes as am
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError

from .helpers import episode_record

ROOT = pathlib.Path(__file__).resolve().parents[2]
DT = 0.01


def random_states(robot, n, seed):
    """Reachable random states and path samples: X, Xd, Xdd, zeta, zd (n, 3) each."""
    rng = np.random.default_rng(seed)
    X = rng.uniform([-0.08, -0.08, -0.6], [0.08, 0.08, 0.6], (4 * n, 3))
    zeta = rng.uniform(-0.25, 0.25, (4 * n, 3))
    ok = robot.is_reachable(X, zeta)
    X, zeta = X[ok][:n], zeta[ok][:n]
    Xd, Xdd = rng.normal(size=(len(X), 3)) * 0.1, rng.normal(size=(len(X), 3)) * 0.5
    zd = rng.uniform(-0.17, 0.17, (len(X), 3))
    return X, Xd, Xdd, zeta, zd


# ------------------------------------------------------------------ the interval module
@pytest.mark.parametrize("preset", ["prototype", "with_friction"])
def test_force_map_equals_inverse_dynamics(preset):
    """Exact at zero zetaddot everywhere, at the unit ones at the ends (any one at s = 0), close in between."""
    robot = pkm_env.Robot(preset)
    X, Xd, Xdd, zeta, zd = random_states(robot, 200, 1)
    s = np.array([0.0, 0.004, DT])
    path = [np.repeat(a[:, None], 3, axis=1) for a in (X, Xd, Xdd)]   # the same path sample at every s
    fm = am.zeta_force_map(am.without_friction(robot.params), *path, zeta, zd, s)
    assert fm.guarded.mean() > 0.9
    fric = robot.params.friction_coulomb[3:], robot.params.friction_viscous[3:]
    rng = np.random.default_rng(2)
    n = len(X)
    for j, sj in enumerate(s):
        cases = [np.zeros((n, 3))] + [np.broadcast_to(e, (n, 3)) for e in np.eye(3)]
        if sj == 0:
            cases.append(rng.normal(size=(n, 3)))           # at a fixed state: affine in zetaddot
        for a in cases:
            z, v = zeta + zd * sj + 0.5 * a * sj * sj, zd + a * sj
            ref = robot.inverse_dynamics(X, Xd, Xdd, z, v, a)[:, 3:] - fric[0] * np.sign(v) - np.multiply(fric[1], v)
            got = fm.F0[:, j] + np.einsum("nik,nk->ni", fm.L[:, j], a)
            if sj in (0.0, DT) or not a.any():
                np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-8)
            else:           # interpolated in s: within 0.1 % of the 500 N limit (the margin is 2 %)
                np.testing.assert_allclose(got[fm.guarded], ref[fm.guarded], rtol=0, atol=0.5)


def test_stroke_interval_keeps_the_stroke_and_the_stop():
    zmax, D = 0.3, 0.58
    rng = np.random.default_rng(3)
    n = 20000
    v = rng.uniform(-0.17, 0.17, n)
    room = v * v / (2 * D)                                    # states on or inside the invariant, some on it
    inward = rng.uniform(0, 1, n) ** 4 * 0.1
    z = np.where(v > 0, zmax - room - inward, -zmax + room + inward)
    lo, hi = am.stroke_interval(z, v, DT, zmax, D)
    assert np.all(hi >= -D - 1e-12) and np.all(lo <= D + 1e-12) and np.all(lo <= hi)
    s = np.linspace(0.0, DT, 401)[:, None]
    edge = zmax * (1 + am.TURN_GAP) + 1e-12                   # a turn within the step peaks at most here
    for a in (lo, hi, rng.uniform(lo, hi)):
        zs = z + v * s + 0.5 * a * s * s                      # the whole step, finely
        assert np.all(np.abs(zs) <= edge)
        z1, v1 = zs[-1], v + a * DT
        # the end state can stop at D before either end (so the invariant holds again)
        assert np.all(z1 + np.maximum(v1, 0) ** 2 / (2 * D) <= edge)
        assert np.all(-z1 + np.maximum(-v1, 0) ** 2 / (2 * D) <= edge)
    # tight: a little more than the upper bound breaks the rule where the bound is active
    a = hi + 1e-3
    zs = z + v * s + 0.5 * a * s * s
    v1 = v + a * DT
    broken = (zs.max(0) > zmax) | (zs[-1] + np.maximum(v1, 0) ** 2 / (2 * D) > zmax + 1e-15)
    active = hi < (0.17 - v) / DT                              # not the speed limit
    assert broken[active & (z > 0.2)].mean() > 0.99


def test_combine_keeps_the_primary_and_map_action():
    prim = am.Interval(np.array([-1.0, -1.0, 0.5]), np.array([1.0, 1.0, 2.0]))
    sec = am.Interval(np.array([0.2, 3.0, 1.0]), np.array([2.0, 4.0, 0.0]))   # overlap, disjoint, empty
    lo, hi = am.combine(prim, sec)
    np.testing.assert_array_equal(lo, [0.2, 1.0, 0.5])
    np.testing.assert_array_equal(hi, [1.0, 1.0, 0.5])
    iv = am.Interval(np.array([-2.0, 0.5, -3.0]), np.array([1.0, 2.0, -1.0]))
    np.testing.assert_array_equal(am.map_action(np.full(3, -1.0), iv), iv.lo)
    np.testing.assert_array_equal(am.map_action(np.full(3, 1.0), iv), iv.hi)
    np.testing.assert_array_equal(am.map_action(np.zeros(3), iv), [0.0, 0.5, -1.0])   # zero, else nearest bound
    a = np.linspace(-1, 1, 101)[:, None]
    assert np.all(np.diff(am.map_action(a, iv), axis=0) >= 0)


def test_force_interval_holds_at_the_box_corners():
    rng = np.random.default_rng(4)
    n, P = 500, 3
    F0 = rng.normal(size=(n, P, 3)) * 150
    L = 430 * np.eye(3) + rng.normal(size=(n, P, 3, 3)) * 20
    box = am.Interval(np.full((n, 3), -1.5), np.full((n, 3), 1.5))
    fmax = np.full(3, 490.0)
    lo, hi = am.force_interval(F0, L, box, fmax)
    ok = (lo <= hi) & (lo >= -1.5) & (hi <= 1.5)
    corners = np.array(np.meshgrid(*[[0, 1]] * 3)).reshape(3, -1).T            # (8, 3)
    for i in range(3):
        for ends in (lo, hi):
            for c in corners:           # axis i at its bound, the others at a corner of the box
                a = np.where(c == 1, 1.5, -1.5) * np.ones((n, 3))
                a[:, i] = ends[:, i]
                F = F0 + np.einsum("npij,nj->npi", L, a)
                assert np.all(np.abs(F[ok[:, i], :, i]) <= 490.0 + 1e-9)


def test_unknown_action_mode_lists_the_valid_ones():
    for make in (lambda: gym.make(ENV_ID, action_mode="torque"),
                 lambda: Redundant3PRRRVectorEnv(2, action_mode="torque")):
        with pytest.raises(InvalidInputError, match="'velocity', 'acceleration'"):
            make()


# ------------------------------------------------------------------ the env
@pytest.mark.parametrize("preset", ["prototype", "with_friction"])
def test_random_actions_keep_the_limits(preset):
    """100,000 steps of uniform random actions on random tasks (numba backend where available)."""
    n, steps = 500, 200
    env = Redundant3PRRRVectorEnv(n, task="random", task_pool=12, action_mode="acceleration", robot_params=preset)
    env.reset(seed=0)
    c = env._core
    rng = np.random.default_rng(1)
    flagged = 0
    for _ in range(steps):
        _, _, terminated, _, info = env.step(rng.uniform(-1, 1, (n, 3)).astype(np.float32))
        live = info["_t"]                    # the envs that stepped (next_step autoreset)
        reasons = info.get("termination_reason", np.full(n, ""))
        assert not np.any(terminated & (reasons == "stroke"))
        assert np.all(np.abs(c.zd[live]) <= c.vmax * (1 + 1e-9))
        assert np.all(np.abs(c.zeta[live]) <= c.params.zeta_max)
        bad = live & (c.ratio[:, 3:].max(-1) > 1.0)      # peak zeta force / limit over the step's sub-samples
        assert not (bad & ~info["action_infeasible"]).any()
        assert not (terminated & ~info["action_infeasible"]).any()         # "unreachable" only where flagged
        flagged += int(info["action_infeasible"][live].sum())
    assert flagged < 0.02 * n * steps


def test_forces_at_the_sub_samples_by_inverse_dynamics():
    """The 1 ms record of random-action episodes through ``Robot.inverse_dynamics``: zeta forces within limit."""
    env = Redundant3PRRR(task="random", episode_scores="exact", action_mode="acceleration")
    robot, limit = env.robot, env.robot.params.effort_limit_array[3:]
    rng = np.random.default_rng(5)
    checked = 0
    for ep in range(6):
        info, r = episode_record(env, lambda: rng.uniform(-1, 1, 3), ep)
        assert info["action_mode"] == "acceleration"
        keep = r["keep"]
        assert np.all(robot.is_reachable(r["X"][keep], r["zeta"][keep]))
        F = robot.inverse_dynamics(*(r[k][keep] for k in ("X", "Xd", "Xdd", "zeta", "zd", "zdd")))[:, 3:]
        assert np.all(np.abs(F) <= limit)
        assert np.all(np.abs(r["zd"][r["done"]]) <= robot.params.zeta_speed_limit * (1 + 1e-9))
        checked += keep.sum()
    assert checked > 3000


@pytest.mark.parametrize("action_mode", ["velocity", "acceleration"])
@pytest.mark.parametrize("preset", ["prototype", "with_friction"])
def test_numba_equals_numpy(action_mode, preset):
    from pkm_env.envs import numba_available

    if not numba_available():                 # not installed, or PKM_ENV_BACKEND=numpy (no compiled kernels loaded)
        pytest.skip("numba backend not available")
    runs = []
    for backend in ("numba", "numpy"):
        env = Redundant3PRRRVectorEnv(32, task="random", task_pool=4, robot_params=preset, action_mode=action_mode)
        env._core.backend = backend
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        runs.append([env.step(rng.uniform(-1.2, 1.2, (32, 3))) for _ in range(120)])
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(*runs):
        np.testing.assert_allclose(o1, o2, atol=1e-6)
        np.testing.assert_allclose(r1, r2, rtol=1e-8, atol=1e-8)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(i1["action_infeasible"], i2["action_infeasible"])


@pytest.mark.parametrize("dt, preset", [(0.01, "with_friction"), (0.1, "prototype")])
def test_compiled_interval_equals_the_numpy_interval(dt, preset):
    """The compiled interval kernel (blocks of envs, vectorised evaluations) against
    ``AccelerationMode.accelerations`` on the states of random tasks: 37 envs (two full blocks and a
    tail), every 3rd step of random motions; at dt = 0.1 s paths turn by more than 0.1 rad in a step."""
    pytest.importorskip("numba")
    from pkm_env.evaluator.interval_nb import B, interval_nb
    from pkm_env.evaluator.numpy_backend import quintic_path

    n = 2 * B + 5
    env = Redundant3PRRRVectorEnv(n, task="random", robot_params=preset, action_mode="acceleration", dt=dt)
    env.reset(seed=7)
    c, rng = env._core, np.random.default_rng(1)
    s = np.concatenate([[0.0], c.offsets])
    compared = infeasible = 0
    for k in range(60):
        a = rng.uniform(-1.2, 1.2, (n, 3))
        if k % 3 == 0:
            acc, flag = np.empty((n, 3)), np.empty(n, bool)
            interval_nb(c._kv_nf, c.offsets, a, c.zeta, c.zd, c.step_idx, c.X0, c.dX, c.T, c._am, acc, flag)
            X, Xd, Xdd = quintic_path(c.X0, c.dX, c.T, (c.step_idx * c.dt)[:, None] + s)
            ref, guaranteed = c.accel.accelerations(np.clip(a, -1, 1), c.zeta, c.zd, X, Xd, Xdd, s)
            np.testing.assert_allclose(acc, ref, rtol=1e-7, atol=1e-9)
            np.testing.assert_array_equal(flag, ~guaranteed)
            compared += n
            infeasible += int(flag.sum())
        env.step(a)
    assert compared >= 20 * n and infeasible < compared


@pytest.mark.parametrize("action_mode", ["velocity", "acceleration"])
def test_vector_env_equals_single_envs(action_mode):
    n, steps = 3, 250
    vec = Redundant3PRRRVectorEnv(n, task="random", action_mode=action_mode)
    singles = [Redundant3PRRR(task="random", action_mode=action_mode) for _ in range(n)]
    o, _ = vec.reset(seed=7)
    np.testing.assert_array_equal(o, np.stack([e.reset(seed=7 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(2)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        ov, rv, tev, trv, iv = vec.step(a)
        if (tev | trv).any():
            break
        for i, e in enumerate(singles):
            os_, rs, tes, trs, is_ = e.step(a[i])
            np.testing.assert_array_equal(ov[i], os_)
            assert rv[i] == rs and tev[i] == tes and trv[i] == trs
            assert iv["action_infeasible"][i] == is_["action_infeasible"]


@pytest.mark.parametrize("action_mode", ["velocity", "acceleration"])
def test_check_env_clean(action_mode):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(ENV_ID, task="random", action_mode=action_mode).unwrapped)
    assert [str(w.message) for w in caught] == []
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(Redundant3PRRR(task="random", action_mode=action_mode), warn=True)
    assert [str(w.message) for w in caught] == []


def test_docs_page_repeats_the_acceleration_section():
    def section(text, name="Action Space, acceleration mode"):
        return text.split(f"## {name}\n", 1)[1].split("\n## ", 1)[0].strip()

    doc = inspect.getdoc(Redundant3PRRR)
    page = (ROOT / "docs" / "environment.md").read_text()
    assert section(page) == section(doc)
    rows = [ln for ln in section(doc).splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(rows) == Redundant3PRRR(action_mode="acceleration").action_space.shape[0]
    assert all(r.rstrip(" |").endswith("| -1 | 1") for r in rows)


def test_stroke_rule_at_the_stroke_end_stays_finite():
    """Round-off can leave a carriage at (or 1e-12 m beyond) the rule's zmax with a speed of ~1e-9 m/s
    outward: a turning bound with the turning point at zmax is then ~1e280 m/s^2 (it drove a training run's
    reward to NaN). The bound stays finite, brakes within the acceleration box, and a step at it keeps the
    stroke to the env's 1e-9 margin; the compiled rule equals it."""
    zmax, D = 0.3, 0.58
    z = np.array([zmax, zmax + 1e-12, zmax - 1e-15, -zmax, -zmax - 1e-12])
    v = np.array([6e-9, 1e-8, 3e-9, -6e-9, -1e-8])
    lo, hi = am.stroke_interval(z, v, DT, zmax, D)
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)
    assert np.all(hi[:3] >= -am.TURN_FACTOR * D) and np.all(hi[:3] < 0)        # brakes, within the box
    assert np.all(lo[3:] <= am.TURN_FACTOR * D) and np.all(lo[3:] > 0)
    s = np.linspace(0.0, DT, 401)[:, None]
    for sel, a in ((slice(0, 3), hi[:3]), (slice(3, 5), lo[3:])):
        zs = z[sel] + v[sel] * s + 0.5 * a * s * s
        assert np.all(np.abs(zs) <= zmax * (1 + 1e-9))
    assert am.TURN_FACTOR == am.ACCEL_BOX_FACTOR / am.BRAKE_FRACTION
    _assert_the_compiled_stroke_rule_equals(z, v, lo, hi, zmax, D, abs_tol=1e-12)


def _assert_the_compiled_stroke_rule_equals(z, v, lo, hi, zmax, D, abs_tol):
    """The compiled rule's constants are the numpy rule's, and its bounds are ``lo``, ``hi`` (..., per axis)."""
    pytest.importorskip("numba")
    from pkm_env.evaluator import interval_nb

    assert (interval_nb.TURN_FACTOR, interval_nb.TURN_GAP, interval_nb.TURN_FLOOR) == \
        (am.TURN_FACTOR, am.TURN_GAP, am.TURN_FLOOR)
    for zi, vi, hii, loi in zip(z, v, hi, lo):
        assert interval_nb._upper_stroke.py_func(zi, vi, DT, zmax, D) == pytest.approx(hii, rel=1e-12, abs=abs_tol)
        assert -interval_nb._upper_stroke.py_func(-zi, -vi, DT, zmax, D) == pytest.approx(loi, rel=1e-12, abs=abs_tol)


def test_stroke_rule_at_the_stroke_end_asks_only_what_the_tiny_speed_needs():
    """A carriage that round-off left on the rule's zmax with ~1e-9 m/s outward turns TURN_GAP * zmax beyond it.

    Before, the turning bound (turning point at zmax) asked for the acceleration box there, twice the force
    limit's acceleration: test task 20351 of `distil-accel-ensemble` became infeasible, peak effort ratio
    2.0, from a carriage at rest on its stroke end. Now the bound is v^2 / (2 gap) to zmax (1 + TURN_GAP)
    (~1e-7 m/s^2), inside the judge's stroke (LIMIT_FACTOR); the compiled rule is the same.
    """
    zmax_judge, D = 0.3, 0.58
    zmax = zmax_judge * (1 - 1e-9)                                  # the env's rule (AccelerationMode.zmax)
    z = np.array([zmax, zmax - 1e-11, zmax + 5e-12, -zmax, -zmax + 1e-12])
    v = np.array([3.2e-9, 1e-9, 6e-9, -3.2e-9, -1e-8])
    lo, hi = am.stroke_interval(z, v, DT, zmax, D)
    turn = [0, 2]                                                   # the others end the step at rest first
    np.testing.assert_allclose(hi[turn], -v[turn] ** 2 / (2.0 * (zmax * (1 + am.TURN_GAP) - z[turn])), rtol=1e-12)
    assert np.all(np.abs(hi[:3]) < 1e-5) and np.all(np.abs(lo[3:]) < 1e-5)  # nothing near the box (2.3 m/s^2)
    _assert_the_compiled_stroke_rule_equals(z, v, lo, hi, zmax, D, abs_tol=1e-15)


@pytest.mark.parametrize("v0", [3.2e-9, 1e-7, 1e-5, 1e-3])
def test_a_carriage_pushed_into_its_stroke_end_stays_inside_without_the_box(v0):
    """Ten seconds of steps at the rule's upper bound (a policy pushing outward), from the end with speed v0:
    every step's acceleration is >= -D (the invariant's braking, far from the 4 D box) and the carriage
    stays inside the judge's stroke, the positions sampled every 0.1 ms (exact kinematics of each step)."""
    from pkm_env.limits import LIMIT_FACTOR

    zmax_judge, D = 0.3, 0.58
    zmax = zmax_judge * (1 - 1e-9)
    z, vz = zmax - v0 * v0 / (2 * D), v0                     # on the invariant's curve E = zmax
    s = np.linspace(0.0, DT, 101)
    worst_a, worst_z = 0.0, -np.inf
    for _ in range(1000):
        a = float(am.stroke_interval(np.array([z]), np.array([vz]), DT, zmax, D).hi[0])
        a = min(a, 2.0)                                      # the policy's push, capped by the rule
        worst_a = min(worst_a, a)
        worst_z = max(worst_z, float(np.max(z + vz * s + 0.5 * a * s * s)))
        z, vz = z + vz * DT + 0.5 * a * DT * DT, vz + a * DT
    assert worst_a >= -D * (1 + 1e-9)
    assert worst_z <= zmax_judge * LIMIT_FACTOR


def test_env_step_from_the_stroke_end_stays_finite():
    """The env's step from a carriage at its stroke end with a tiny outward speed (both backends' kernel):
    no termination, finite reward and observation, for every action."""
    env = Redundant3PRRR(task="rotate-singular", action_mode="acceleration")
    for action in ([1.0, 1.0, 1.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 0.0]):
        env.reset(seed=0)
        c = env._core
        c.zeta[0, 0] = env.robot.params.zeta_max * (1.0 - 1e-9)
        c.zd[0, 0] = 6e-9
        obs, reward, terminated, truncated, info = env.step(np.array(action, np.float32))
        assert np.isfinite(reward) and np.all(np.isfinite(obs)), (action, reward)
        assert info.get("termination_reason") != "stroke", action
