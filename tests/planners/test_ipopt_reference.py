import numpy as np
import pytest

import pkm_env
from planners.ddp import StageModel, solve

pytest.importorskip("casadi")

from planners.casadi_dynamics import casadi_inverse_dynamics  # noqa: E402
from planners.ipopt_reference import solve_ipopt  # noqa: E402


def test_energy_based_inverse_dynamics_matches_the_model(robot, rng):
    """Two derivations: eq. (18) in full coordinates (the model) and virtual work on T(p, pdot) by AD."""
    f = casadi_inverse_dynamics(robot.params)
    task = pkm_env.make_task("rotate-singular")
    for _ in range(6):
        X = np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.6, -0.3)]
        z = task.start_zeta + rng.uniform(-0.03, 0.03, 3)
        Xd, Xdd, zd, zdd = (rng.normal(0, s, 3) for s in (0.1, 1.0, 0.1, 1.0))
        a = np.asarray(f(z, zd, zdd, X, Xd, Xdd)).ravel()
        b = robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd)
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-9)


def test_ddp_matches_ipopt_on_a_penalised_problem(robot):
    """A short horizon of rotate-singular with effort, speed and stroke penalties active."""
    task = pkm_env.make_task("rotate-singular")
    n = 15
    dt = np.full(n, 0.02)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    ref = task.start_zeta + np.outer(0.2 * t**2, [1.0, 1.0, 1.0])      # wants to accelerate hard
    model = StageModel(dt, ref, robot=robot, task=task, w_effort=1e3, w_speed=1e3, w_stroke=1e3, rho=0.25)
    x0 = np.r_[task.start_zeta, np.zeros(3)]
    ddp = solve(model, x0, np.zeros((n, 3)))
    ipo = solve_ipopt(model, x0)
    assert ipo["status"] == "Solve_Succeeded" and ddp.converged
    assert ddp.cost == pytest.approx(ipo["cost"], rel=1e-4)
    # the effort penalty is active at the optimum (the test exercises it)
    from planners._common import efforts_along
    eff = efforts_along(robot, task, t[:-1], ddp.xs[:-1, :3], ddp.xs[:-1, 3:], ddp.us) / robot.params.effort_limit_array
    assert np.max(np.abs(eff)) > 0.25 + 0.05
