import numpy as np
import pytest

import pkm_env
import planners
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion

BENCH = ["rotate-singular", "line-singular"]
try:
    import casadi  # noqa: F401
    _OPTIMAL = ["optimal"]
except ImportError:                       # the optimal planner needs the extra `bench`
    _OPTIMAL = []
NAMES = ["truncated", "ikr", "ddp", "ddp-effort"] + _OPTIMAL


def test_registry_and_errors(robot):
    assert set(planners.PLANNERS) == {"truncated", "ikr", "ddp", "ddp-effort", "optimal", "mpc"}
    task = pkm_env.make_task("rotate-singular")
    with pytest.raises(InvalidInputError, match="truncated, ikr, ddp, ddp-effort"):
        planners.plan("nope", robot, task)
    with pytest.raises(InvalidInputError, match="unknown option"):
        planners.plan("ikr", robot, task, gian=3.0)
    with pytest.raises(InvalidInputError, match="gain"):
        planners.plan("ikr", robot, task, gain=-1.0)


@pytest.mark.parametrize("task_id", BENCH)
@pytest.mark.parametrize("name", NAMES)
def test_plan_inside_stroke_and_consistent(planned, name, task_id):
    robot, task, res = planned(name, task_id)
    assert res.planner == name and res.task_id == task_id and res.success, res.message
    n = task.sample_times().size
    for a in (res.zeta, res.zetadot, res.zetaddot):
        assert a.shape == (n, 3) and np.all(np.isfinite(a))
    np.testing.assert_array_equal(res.t, task.sample_times())
    assert np.max(np.abs(res.zeta)) <= robot.params.zeta_max + 1e-12
    assert res.planning_time_s > 0 and res.nit >= 1
    dt = np.diff(res.t)[:, None]
    # the motion the env executes: zetaddot constant over each control step (sample i + 1's step), exact
    np.testing.assert_allclose(np.diff(res.zetadot, axis=0), dt * res.zetaddot[1:], atol=1e-12)
    np.testing.assert_allclose(np.diff(res.zeta, axis=0), dt * res.zetadot[:-1] + 0.5 * dt**2 * res.zetaddot[1:],
                               atol=1e-12)
    assert res.actions.shape == (150, 3) and res.dt == 0.01 and np.max(np.abs(res.actions)) <= 1.0
    own = res.native                # the planner's own motion (None for a planner of env actions)
    if name == "truncated":       # exact quintic: compare with the trapezoidal rule to O(dt^3)
        np.testing.assert_allclose(np.diff(own.zeta, axis=0), 0.5 * dt * (own.zetadot[1:] + own.zetadot[:-1]),
                                   atol=1e-9)
    elif name == "ikr":           # central differences of the integrated positions
        np.testing.assert_allclose(own.zetadot, np.gradient(own.zeta, own.t, axis=0), atol=1e-12)
        np.testing.assert_allclose(own.zetaddot, np.gradient(own.zetadot, own.t, axis=0), atol=1e-9)
    elif own is not None:         # constant zetaddot per interval: exact kinematics
        np.testing.assert_allclose(np.diff(own.zetadot, axis=0), dt * own.zetaddot[:-1], atol=1e-12)
        np.testing.assert_allclose(np.diff(own.zeta, axis=0),
                                   dt * own.zetadot[:-1] + 0.5 * dt**2 * own.zetaddot[:-1], atol=1e-12)
    if name != "truncated":       # IKR and DDP start at rest at the task's start configuration
        np.testing.assert_allclose(res.zeta[0], task.start_zeta, atol=1e-12)
        np.testing.assert_allclose(res.zetadot[0], 0.0, atol=1e-12)
    else:                         # truncated at rest at its own zeta_i, where the env is started to execute it
        np.testing.assert_allclose(res.zeta[0], res.start.zeta, atol=1e-12)
        np.testing.assert_allclose(res.zetadot[0], 0.0, atol=1e-12)


@pytest.mark.parametrize("task_id", BENCH)
def test_ddp_cost_not_above_ikr_reference(planned, task_id):
    from planners.ddp import StageModel, rollout
    from planners.global_opt import _setup

    robot, task, res = planned("ddp", task_id)
    assert res.diagnostics["cost"] <= res.diagnostics["reference_cost"] * (1 + 1e-12)
    # independently: the cost of the IKR accelerations in the same discretised problem
    ref, t, counts, dt, ref_nodes, u0, x0 = _setup(robot, task, None, 5, planners.ikr.DEFAULTS["gain"])
    model = StageModel(dt, ref_nodes)
    J_ikr = model.calc(model.create_data(), rollout(model, x0, u0), u0)
    assert res.diagnostics["cost"] <= J_ikr
    assert res.diagnostics["reference_cost"] == pytest.approx(J_ikr, rel=1e-9)


def test_ikr_gain_trades_rigidity(robot):
    """A low gain lags behind the optimum of phi: lower rigidity than the high-gain reference."""
    task = pkm_env.make_task("rotate-singular")
    lo = planners.plan("ikr", robot, task, gain=0.05)
    hi = planners.plan("ikr", robot, task)
    s_lo = score_motion(robot, task, lo.t, lo.zeta, lo.zetadot, lo.zetaddot, disturbance=False)
    s_hi = score_motion(robot, task, hi.t, hi.zeta, hi.zetadot, hi.zetaddot, disturbance=False)
    assert s_hi.min_rigidity > s_lo.min_rigidity + 0.1


def test_ikr_phi_rigidity_term_is_the_frobenius_condition(robot, rng):
    """phi's rigidity term against numpy: 3 / (|A_hat|_F |A_hat^-1|_F); and its penalties' signs."""
    from planners.ikr import phi

    X = np.array([0.02, -0.01, -0.5])
    Z = rng.uniform(-0.3, 0.3, (3000, 3))
    Z = Z[robot.is_reachable(X, Z)]
    v = phi(robot.params, X, Z, w_stroke=0.0, w_reach=0.0)
    A, _ = robot.velocity_matrices(X, Z)
    A_hat = A * np.array([1.0, 1.0, 1.0 / robot.params.h])
    cond_f = np.linalg.norm(A_hat, axis=(-1, -2)) * np.linalg.norm(np.linalg.inv(A_hat), axis=(-1, -2))
    np.testing.assert_allclose(v, 3.0 / cond_f, atol=1e-12)
    assert np.all(v <= 1.0 + 1e-12) and np.all(v >= robot.rigidity(X, Z) - 1e-12)   # kappa <= 3/cond_F <= 1
    full = phi(robot.params, X, Z)
    assert np.all(full <= v + 1e-15)                 # the barrier terms only subtract


@pytest.mark.parametrize("name", ["ikr", "ddp", "ddp-effort"] + _OPTIMAL)
def test_random_task(name):
    robot = pkm_env.Robot()
    task = pkm_env.make_task("random", seed=2, robot=robot)
    res = planners.plan(name, robot, task)
    assert res.success and res.seed == 2 and np.max(np.abs(res.zeta)) <= robot.params.zeta_max
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    if name in ("ddp-effort", "optimal"):
        assert s.feasible
