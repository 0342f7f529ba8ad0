import numpy as np
import pytest
from scipy.optimize import brentq

from pkm_env import InvalidInputError, Robot, RobotParams, UnreachableError
from pkm_env import dynamics as D
from pkm_env.kinematics import wrap_angle

from .helpers import body_poses, fd_derivative, masses, random_motion

PRESETS = [RobotParams.prototype(), RobotParams.links_only()]

# 8th-order central second-derivative weights
FD2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])


def _bodies_at(robot, X, zeta):
    theta, beta = robot.inverse_kinematics(X, zeta)
    pos, ang = body_poses(robot.params, X, zeta, theta, beta)
    return pos, ang, theta


def _kinetic_energy_from_bodies(robot, motion, t, h=1e-3):
    """T(t) from body velocities obtained by 8th-order time differences of the body poses (not from M)."""
    p = robot.params
    m, inertia = masses(p)
    X, *_ , z, _, _ = motion(t)
    pos0, ang0, th0 = _bodies_at(robot, X, z)

    def poses(tt):
        Xk, *_ , zk, _, _ = motion(tt)
        pos, ang, th = _bodies_at(robot, Xk, zk)
        return np.concatenate([pos.reshape(pos.shape[:-2] + (-1,)), wrap_angle(ang - ang0),
                               wrap_angle(th - th0), zk], axis=-1)

    vel = fd_derivative(poses, t, h)
    v = vel[..., :20].reshape(vel.shape[:-1] + (10, 2))
    omega, thd, zd = vel[..., 20:30], vel[..., 30:33], vel[..., 33:36]
    T = 0.5 * np.sum(m * np.sum(v * v, -1), -1) + 0.5 * np.sum(inertia * omega**2, -1)
    T = T + 0.5 * p.drive_mass_zeta * np.sum(zd**2, -1) + 0.5 * p.drive_inertia_theta * np.sum(thd**2, -1)
    return T


@pytest.mark.parametrize("params", PRESETS, ids=["prototype", "links_only"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_power_balance(params, seed):
    """tau . Thetadot + wrench . Xdot = dT/dt with T from body velocities, along random quintic motions."""
    robot = Robot(params)
    rng = np.random.default_rng(seed)
    motion = random_motion(rng, T=0.8)
    t = np.linspace(0.1, 0.7, 7)
    X, Xd, Xdd, z, zd, zdd = motion(t)
    w = rng.normal(size=3) * np.array([2.0, 2.0, 0.3])
    tau = robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd, wrench=w)
    Thd = robot.joint_velocities(X, Xd, z, zd)
    power = np.sum(tau * Thd, -1) + Xd @ w
    dTdt = fd_derivative(lambda tt: _kinetic_energy_from_bodies(robot, motion, tt), t, 1e-3)
    scale = np.max(np.sum(np.abs(tau * Thd), -1))
    np.testing.assert_allclose(power, dTdt, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("params", PRESETS, ids=["prototype", "links_only"])
def test_virtual_work(params, rng):
    """d'Alembert: sum_j (m a . dr + I alpha dphi) = tau . dTheta + w . dX for 6 independent virtual motions.

    Body accelerations by time differences and virtual displacements by differences of the IK positions;
    solving the 6 equations for tau gives an independent inverse dynamics.
    """
    robot = Robot(params)
    p = robot.params
    m, inertia = masses(p)
    motion = random_motion(rng, T=0.8)
    t0 = 0.37
    X, Xd, Xdd, z, zd, zdd = (a for a in motion(np.array(t0)))
    w = np.array([1.5, -2.0, -0.3])
    pos0, ang0, th0 = _bodies_at(robot, X, z)
    h = 1e-3
    acc_pos = sum(c * _bodies_at(robot, motion(np.array(t0 + k * h))[0], motion(np.array(t0 + k * h))[3])[0]
                  for c, k in zip(FD2, range(-4, 5))) / h**2
    acc_ang = sum(c * wrap_angle(_bodies_at(robot, motion(np.array(t0 + k * h))[0],
                                            motion(np.array(t0 + k * h))[3])[1] - ang0)
                  for c, k in zip(FD2, range(-4, 5))) / h**2
    acc_th = acc_ang[3:6]
    eps = 1e-6
    rows, rhs = [], []
    for d in np.eye(6):
        dX, dz = d[:3], d[3:]
        pp, ap, tp = _bodies_at(robot, X + eps * dX, z + eps * dz)
        pm, am, tm = _bodies_at(robot, X - eps * dX, z - eps * dz)
        dr, dphi, dth = (pp - pm) / (2 * eps), wrap_angle(ap - am) / (2 * eps), wrap_angle(tp - tm) / (2 * eps)
        work_inertia = (np.sum(m[:, None] * acc_pos * dr) + np.sum(inertia * acc_ang * dphi)
                        + p.drive_mass_zeta * zdd @ dz + p.drive_inertia_theta * acc_th @ dth)
        rows.append(np.concatenate([dth, dz]))
        rhs.append(work_inertia - w @ dX)
    tau_vw = np.linalg.solve(np.array(rows), np.array(rhs))
    tau = robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd, wrench=w)
    np.testing.assert_allclose(tau, tau_vw, rtol=0, atol=1e-6 * np.abs(tau).max())


def test_links_only_differs_by_the_drive_inertias_only(rng):
    proto, links = Robot(), Robot("links_only")
    motion = random_motion(rng)
    X, Xd, Xdd, z, zd, zdd = motion(np.linspace(0.1, 0.9, 5))
    diff = proto.inverse_dynamics(X, Xd, Xdd, z, zd, zdd) - links.inverse_dynamics(X, Xd, Xdd, z, zd, zdd)
    thdd = proto.chain_motion(X, Xd, Xdd, z, zd, zdd).theta_ddot
    expected = np.concatenate([proto.params.drive_inertia_theta * thdd, proto.params.drive_mass_zeta * zdd], -1)
    np.testing.assert_allclose(diff, expected, rtol=1e-9, atol=1e-9)


def test_mass_matrix_is_the_paper_sum_of_partial_velocity_matrices(links_only, rng):
    """M_i = sum_j K_ij^T mu_j K_ij (eq. 10) with the K_ij of eq. (8), written out here independently."""
    p = links_only.params
    q = rng.normal(size=12)
    M = links_only.mass_matrix(q)
    for i in range(3):
        g, th, be = p.gamma[i], q[3 * i + 1], q[3 * i + 2]
        K1 = np.array([[np.cos(g), 0, 0], [np.sin(g), 0, 0], [0, 0, 0]])
        K2 = np.array([[np.cos(g), -p.s2 * np.sin(th), 0], [np.sin(g), p.s2 * np.cos(th), 0], [0, 1, 0]])
        K3 = np.array([[np.cos(g), -p.l2 * np.sin(th), -p.s3 * np.sin(be)],
                       [np.sin(g), p.l2 * np.cos(th), p.s3 * np.cos(be)], [0, 0, 1]])
        mus = [np.diag([p.m1, p.m1, 0.0]), np.diag([p.m2, p.m2, p.I2]), np.diag([p.m3, p.m3, p.I3])]
        Mi = sum(K.T @ mu @ K for K, mu in zip([K1, K2, K3], mus))
        np.testing.assert_allclose(M[3 * i:3 * i + 3, 3 * i:3 * i + 3], Mi, atol=1e-15)
    np.testing.assert_allclose(np.diag(M)[9:], [p.mN, p.mN, p.IN])
    assert np.count_nonzero(M[:9, 9:]) == 0


def test_bias_is_eq17_by_finite_differences_of_M(robot, rng):
    q, qd = rng.normal(size=12), rng.normal(size=12)
    h = 1e-6
    dM = np.stack([(robot.mass_matrix(q + h * e) - robot.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(12)])
    Mdot = np.einsum("kij,k->ij", dM, qd)
    dTdq = 0.5 * np.einsum("i,kij,j->k", qd, dM, qd)
    np.testing.assert_allclose(robot.bias(q, qd), Mdot @ qd - dTdq, atol=1e-8)


def test_constraint_jacobian_by_finite_differences(robot, rng):
    q = rng.normal(size=12)
    h = 1e-7
    G_fd = np.stack([(robot.constraints(q + h * e) - robot.constraints(q - h * e)) / (2 * h) for e in np.eye(12)], -1)
    np.testing.assert_allclose(robot.constraint_jacobian(q), G_fd, atol=1e-8)


def test_full_coordinates_satisfy_the_constraints_and_their_derivatives(robot, rng):
    X, Xd, Xdd, z, zd, zdd = random_motion(rng)(np.linspace(0.1, 0.9, 4))
    q, qd, qdd = robot.full_coordinates(X, Xd, Xdd, z, zd, zdd)
    G = robot.constraint_jacobian(q)
    h = 1e-6
    Gd = (robot.constraint_jacobian(q + h * qd) - robot.constraint_jacobian(q - h * qd)) / (2 * h)
    assert np.abs(robot.constraints(q)).max() < 1e-14
    assert np.abs(np.einsum("nij,nj->ni", G, qd)).max() < 1e-13
    assert np.abs(np.einsum("nij,nj->ni", G, qdd) + np.einsum("nij,nj->ni", Gd, qd)).max() < 1e-7


def test_literal_eq18_equals_the_closed_form(robot, rng):
    X, Xd, Xdd, z, zd, zdd = random_motion(rng)(np.linspace(0.05, 0.95, 9))
    w = rng.normal(size=(9, 3))
    q, qd, qdd = robot.full_coordinates(X, Xd, Xdd, z, zd, zdd)
    tau_q, lam = robot.inverse_dynamics_q(q, qd, qdd, wrench=w)
    np.testing.assert_allclose(robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd, wrench=w), tau_q,
                               rtol=1e-9, atol=1e-9 * np.abs(tau_q).max())
    # and eq. (15) then holds on all 12 rows
    M, _, G, b = robot.dynamics_terms(q, qd)
    gen = np.zeros((9, 12))
    gen[:, D.ACTUATED_IDX] = tau_q
    gen[:, D.X_IDX] = w
    res = np.einsum("nij,nj->ni", M, qdd) + b + np.einsum("nji,nj->ni", G, lam) - gen
    assert np.abs(res).max() < 1e-9 * np.abs(tau_q).max()


def test_batch_equals_loop_for_inverse_dynamics(robot, rng):
    X, Xd, Xdd, z, zd, zdd = random_motion(rng)(np.linspace(0.05, 0.95, 6))
    batch = robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd)
    for k in range(6):
        np.testing.assert_allclose(batch[k], robot.inverse_dynamics(X[k], Xd[k], Xdd[k], z[k], zd[k], zdd[k]),
                                   rtol=1e-13, atol=1e-12)
    lead = robot.inverse_dynamics(X[None], Xd[None], Xdd[None], z[None], zd[None], zdd[None])
    np.testing.assert_allclose(lead[0], batch, rtol=1e-13)


def test_static_wrench_balance(robot):
    """At rest the efforts balance the wrench through the Jacobian: J^T-duality w . dX = tau . dTheta."""
    X, z = np.array([0.01, 0.02, -0.2]), np.array([0.05, 0.0, -0.05])
    zero = np.zeros(3)
    w = np.array([3.0, -1.0, -0.3])
    tau = robot.inverse_dynamics(X, zero, zero, z, zero, zero, wrench=w)
    J = robot.jacobian(X, z)
    np.testing.assert_allclose(tau, -J.T @ w, rtol=1e-10, atol=1e-12)


def test_friction_adds_coulomb_and_viscous_terms(rng):
    fr, plain = Robot("with_friction"), Robot()
    X, Xd, Xdd, z, zd, zdd = random_motion(rng)(np.array([0.3, 0.6]))
    diff = fr.inverse_dynamics(X, Xd, Xdd, z, zd, zdd) - plain.inverse_dynamics(X, Xd, Xdd, z, zd, zdd)
    Thd = plain.joint_velocities(X, Xd, z, zd)
    p = fr.params
    np.testing.assert_allclose(diff, np.array(p.friction_coulomb) * np.sign(Thd) + np.array(p.friction_viscous) * Thd,
                               atol=1e-9)


def test_kinetic_energy_equals_body_sum(robot, rng):
    motion = random_motion(rng)
    t = np.array([0.4])
    q, qd, _ = robot.full_coordinates(*motion(t))
    np.testing.assert_allclose(robot.kinetic_energy(q, qd), _kinetic_energy_from_bodies(robot, motion, t), rtol=1e-8)


def test_singular_pose_gives_documented_inf(robot):
    zero = np.zeros(3)

    def det(a):
        return robot.det_A_hat([0.0, 0.0, a], zero)

    a_star = brentq(det, np.deg2rad(-45), np.deg2rad(-35), xtol=1e-15)
    tau = robot.inverse_dynamics([0.0, 0.0, a_star], [0, 0, 0.1], zero, zero, zero, zero)
    assert np.all(np.isinf(tau))
    assert robot.rigidity([0.0, 0.0, a_star], zero) < 1e-9
    # next to it the efforts are finite but large
    near = robot.inverse_dynamics([0.0, 0.0, a_star + 1e-3], [0, 0, 0.1], zero, zero, zero, zero,
                                  wrench=[0, 0, -0.3])
    assert np.all(np.isfinite(near)) and np.abs(near).max() > 10 * robot.params.effort_limits[0]


def test_inverse_dynamics_bad_input(robot):
    zero = np.zeros(3)
    with pytest.raises(InvalidInputError, match="Xddot"):
        robot.inverse_dynamics(zero, zero, [np.nan, 0, 0], zero, zero, zero)
    with pytest.raises(InvalidInputError, match="wrench"):
        robot.inverse_dynamics(zero, zero, zero, zero, zero, zero, wrench=[1.0, 2.0])
    with pytest.raises(UnreachableError):
        robot.inverse_dynamics([0.15, 0.15, 0.0], zero, zero, [-0.3, 0.3, 0.3], zero, zero)
    with pytest.raises(InvalidInputError, match="q"):
        robot.mass_matrix(np.zeros(11))
