"""Forward dynamics (pkm_env.simulation): accuracy against independent checks.

Energy conservation, the power balance, an inverse/forward round trip, the constraint residual, and the
documented outcome at a singularity.
"""

import numpy as np
import pytest

import pkm_env
from pkm_env.crosscheck.compare import sin3_motion
from pkm_env.dynamics import ACTUATED_IDX, X_IDX, ZETA_IDX
from pkm_env.simulation import StateDynamics, Trajectory

MOTION = sin3_motion([0.01, -0.01, 0.1], [0.02, 0.015, 0.25], [0.02, -0.03, 0.05], [0.03, 0.02, -0.02], 2 * np.pi)


def zero_efforts(t, q, qd):
    return np.zeros(6)


def test_state_dynamics_matches_model_terms(robot, rng):
    sd = StateDynamics(robot.params)
    for _ in range(10):
        X = np.array([*rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.5, 0.5)])
        q, qd, qdd = robot.full_coordinates(X, rng.normal(0, 0.1, 3), rng.normal(0, 1, 3), rng.uniform(-0.1, 0.1, 3),
                                            rng.normal(0, 0.1, 3), rng.normal(0, 1, 3))
        M, G, _ = sd.mass_and_jacobian(q)
        np.testing.assert_allclose(M, robot.mass_matrix(q), atol=1e-15)
        np.testing.assert_allclose(G, robot.constraint_jacobian(q), atol=1e-15)
        w = rng.normal(0, 1, 3)
        efforts, lam = robot.inverse_dynamics_q(q, qd, qdd, w)
        # forward solve of the saddle-point system returns the accelerations inverse dynamics started from
        qdd2, lam2 = sd.accelerations(q, qd, efforts, w)
        np.testing.assert_allclose(qdd2, qdd, atol=1e-9 * np.abs(qdd).max())
        np.testing.assert_allclose(lam2, lam, atol=1e-9 * np.abs(lam).max())


def test_consistent_state_is_on_the_manifold(robot):
    q0, qd0 = robot.consistent_state([0.02, -0.01, 0.3], [0.1, 0.0, -0.1], [0.05, 0.02, -0.4], [0.01, 0.0, 0.02])
    assert np.abs(robot.constraints(q0)).max() < 1e-14
    assert np.abs(robot.constraint_jacobian(q0) @ qd0).max() < 1e-14
    np.testing.assert_allclose(q0[X_IDX], [0.02, -0.01, 0.3])
    np.testing.assert_allclose(qd0[ZETA_IDX], [0.01, 0.0, 0.02])


def test_free_motion_conserves_energy_and_constraints_over_3s(robot):
    q0, qd0 = robot.consistent_state([0.0, 0.0, 0.1], [0.05, -0.05, 0.0], [0.04, -0.03, 0.6], [0.01, -0.02, 0.015])
    tr = robot.forward_dynamics(np.linspace(0.0, 3.0, 301), q0, qd0, zero_efforts)
    assert tr.completed and tr.events == ()
    assert np.ptp(tr.X[:, 2]) > 0.5                          # it really moves
    KE = tr.kinetic_energy
    np.testing.assert_allclose(KE, robot.kinetic_energy(tr.q, tr.qdot), rtol=1e-12)
    assert np.abs(KE / KE[0] - 1.0).max() < 1e-8
    assert tr.residual.max() < 1e-9
    assert np.abs(np.einsum("kij,kj->ki", robot.constraint_jacobian(tr.q), tr.qdot)).max() < 1e-10


def test_power_balance_with_efforts_and_wrench(robot):
    """T(t) - T(0) equals the integral of efforts . Thetadot + wrench . Xdot (trapezoid, fine grid)."""
    q0, qd0 = robot.consistent_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.02, 0.0, 0.1], [0.0, 0.01, 0.0])
    wrench = np.array([0.5, -0.3, 0.05])

    def efforts(t, q, qd):
        return np.array([0.02 * np.sin(3 * t), -0.01, 0.015 * np.cos(2 * t), 20 * np.sin(5 * t), -10.0, 5.0])

    t = np.linspace(0.0, 0.5, 2001)                          # trapezoid error ~4e-8 of the change
    tr = robot.forward_dynamics(t, q0, qd0, efforts, wrench)
    power = np.sum(tr.efforts * tr.Theta_dot, axis=1) + tr.Xdot @ wrench
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    dT = tr.kinetic_energy - tr.kinetic_energy[0]
    assert np.abs(dT).max() > 1e-2                           # non-trivial energy exchange
    np.testing.assert_allclose(dT, work, atol=2e-7 * np.abs(dT).max())


def test_inverse_dynamics_round_trip_reproduces_motion(robot):
    """Efforts from inverse dynamics of a planned motion, fed back open loop for 0.5 s."""
    t = np.linspace(0.0, 0.5, 501)
    table = robot.inverse_dynamics(*MOTION(np.linspace(0.0, 0.5, 1001)))   # exact at every RK4 stage (0.5 ms grid)

    def efforts(tt, q, qd):
        return table[int(round(tt / 5e-4))]

    X, Xd, _, z, zd, _ = MOTION(0.0)
    q0, qd0 = robot.consistent_state(X, z, Xd, zd)
    tr = robot.forward_dynamics(t, q0, qd0, efforts)
    X_ref, _, _, z_ref, _, _ = MOTION(t)
    assert np.abs(X_ref - X_ref[0]).max() > 0.01             # a 10+ mm / 0.1+ rad motion
    assert np.abs(tr.X[:, :2] - X_ref[:, :2]).max() < 1e-6
    assert np.abs(tr.X[:, 2] - X_ref[:, 2]).max() < 1e-6
    assert np.abs(tr.q[:, ZETA_IDX] - z_ref).max() < 1e-6


def test_friction_dissipates(robot):
    r = pkm_env.Robot(pkm_env.RobotParams.with_friction())
    q0, qd0 = r.consistent_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.02, 0.0, 0.3], [0.02, 0.0, 0.0])
    tr = r.forward_dynamics(np.linspace(0, 0.2, 201), q0, qd0, zero_efforts)
    assert tr.completed
    assert np.all(np.diff(tr.kinetic_energy) <= 1e-15) and tr.kinetic_energy[-1] < 0.9 * tr.kinetic_energy[0]


def test_free_robot_drifting_into_a_singularity_stops_with_an_event(robot):
    """zeta = 0 at alpha = -30 deg rotating towards the type II singularity at -40 deg."""
    q0, qd0 = robot.consistent_state([0.0, 0.0, np.deg2rad(-30.0)], [0, 0, 0], [0.0, 0.0, -1.0], [0, 0, 0])
    t = np.linspace(0.0, 1.0, 1001)
    tr = robot.forward_dynamics(t, q0, qd0, zero_efforts)
    assert isinstance(tr, Trajectory)
    assert not tr.completed and tr.t[-1] < 0.5
    assert [e.kind for e in tr.events] == ["singularity"]
    assert "singularity" in tr.message
    assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.efforts))
    assert tr.rigidity[-1] < 0.05 and tr.residual.max() < 1e-9
    assert tr.q.shape == (tr.t.size, 12) and tr.Theta.shape == (tr.t.size, 6)
    np.testing.assert_allclose(tr.Theta, tr.q[:, ACTUATED_IDX])


@pytest.mark.parametrize("force", [1e8, 1e12])
def test_absurd_efforts_end_with_an_event_not_nan(force):
    r = pkm_env.Robot("links_only")
    q0, qd0 = r.consistent_state([0, 0, 0], [0, 0, 0])
    tr = r.forward_dynamics(np.linspace(0, 1, 1001), q0, qd0,
                            lambda t, q, qd: np.array([force / 100, -force / 100, 0, force, 0, -force]))
    assert not tr.completed and tr.events[-1].kind in ("solver_failure", "singularity")
    assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.qdot)) and tr.residual.max() < 1e-9


def test_non_finite_efforts_stop_the_run(robot):
    q0, qd0 = robot.consistent_state([0, 0, 0], [0, 0, 0])
    tr = robot.forward_dynamics(np.linspace(0, 0.1, 101), q0, qd0,
                                lambda t, q, qd: np.full(6, np.nan) if t > 0.05 else np.zeros(6))
    assert not tr.completed and tr.events[-1].kind == "solver_failure"
    assert 0.04 < tr.t[-1] <= 0.05 and np.all(np.isfinite(tr.efforts)) and np.all(np.isfinite(tr.q))
    with pytest.raises(pkm_env.InvalidInputError, match="efforts"):
        robot.forward_dynamics([0, 0.1], q0, qd0, lambda t, q, qd: np.zeros(5))


def test_stroke_limit_is_recorded_without_stopping(robot):
    q0, qd0 = robot.consistent_state([0.0, 0.0, 0.0], [0.29, 0.0, 0.0], [0, 0, 0], [0.1, 0.0, 0.0])
    tr = robot.forward_dynamics(np.linspace(0, 0.3, 31), q0, qd0, zero_efforts)
    assert "stroke_limit" in [e.kind for e in tr.events]
    assert tr.completed


@pytest.mark.parametrize("kwargs, match", [
    (dict(t=[0.0]), "t"), (dict(t=[0.0, 0.2, 0.1]), "t"), (dict(q0=np.zeros(11)), "q0"),
    (dict(max_step=0.0), "max_step"), (dict(singular_tol=2.0), "singular_tol"), (dict(wrench=[1.0, 2.0]), "wrench"),
])
def test_bad_input_is_rejected(robot, kwargs, match):
    q0, qd0 = robot.consistent_state([0, 0, 0], [0, 0, 0])
    args = dict(t=[0.0, 0.1], q0=q0, qdot0=qd0, efforts=zero_efforts)
    args.update(kwargs)
    with pytest.raises(pkm_env.InvalidInputError, match=match):
        robot.forward_dynamics(**args)
