import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pkm_env import ConvergenceError, InvalidInputError, Robot, RobotParams, UnreachableError
from pkm_env import kinematics as K

from .helpers import fd_derivative, random_motion, u

pose = st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(-np.pi / 3, np.pi / 3))
zetas = st.tuples(*[st.floats(-0.3, 0.3)] * 3)


def _good(robot, X, zeta):
    if not robot.is_reachable(X, zeta) or np.min(robot.reachability_margin(X, zeta)) < 1e-3:
        return False
    theta, beta = robot.inverse_kinematics(X, zeta)
    return robot.rigidity(X, zeta) > 1e-2 and np.min(np.abs(np.sin(beta - theta))) > 1e-2


@settings(max_examples=200, deadline=None)
@given(pose, zetas, st.tuples(*[st.floats(-1, 1)] * 3))
def test_fk_of_ik_roundtrip(X, zeta, offset):
    robot = Robot()
    X, zeta = np.array(X), np.array(zeta)
    assume(_good(robot, X, zeta))
    theta, _ = robot.inverse_kinematics(X, zeta)
    X0 = X + np.array([0.003, 0.003, 0.02]) * np.array(offset)    # start from a nearby "current" pose
    try:
        X_fk = robot.forward_kinematics(theta, zeta, X0=X0)
    except ConvergenceError:      # allowed outcome for a poor guess, never garbage
        assume(False)
    np.testing.assert_allclose(X_fk, X, atol=1e-10, rtol=0)


def test_fk_batch_from_current_pose(robot, rng):
    X = np.stack([rng.uniform(-0.1, 0.1, 200), rng.uniform(-0.1, 0.1, 200), rng.uniform(-0.6, 0.6, 200)], -1)
    zeta = rng.uniform(-0.1, 0.1, (200, 3))
    ok = np.array([_good(robot, x, z) for x, z in zip(X, zeta)])
    X, zeta = X[ok], zeta[ok]
    theta, _ = robot.inverse_kinematics(X, zeta)
    X_fk = robot.forward_kinematics(theta, zeta, X0=X + 0.002)
    assert np.max(np.abs(X_fk - X)) < 1e-10


def test_fk_reports_non_convergence(robot):
    with pytest.raises(ConvergenceError, match="did not converge|working modes"):
        robot.forward_kinematics([0.0, 3.0, -2.0], [0.3, -0.3, 0.3], X0=[0.1, 0.1, 1.0], max_iter=5)


def test_ik_is_the_literal_eq4_plus_root_and_sigma_selects_the_other(robot, rng):
    p = robot.params
    for _ in range(50):
        X = np.array([*rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.8, 0.8)])
        zeta = rng.uniform(-0.2, 0.2, 3)
        if not _good(robot, X, zeta):
            continue
        g = np.asarray(p.gamma)
        rho = X[:2] + p.h * u(X[2] + g + np.pi / 2) - zeta[:, None] * u(g) - p.a * u(g + np.pi / 2)
        e1, e2 = -2 * p.l2 * rho[:, 1], -2 * p.l2 * rho[:, 0]
        e3 = np.sum(rho**2, -1) + p.l2**2 - p.l3**2
        sq = np.sqrt(e1**2 + e2**2 - e3**2)
        plus, minus = 2 * np.arctan((-e1 + sq) / (e3 - e2)), 2 * np.arctan((-e1 - sq) / (e3 - e2))
        theta, beta = robot.inverse_kinematics(X, zeta)
        np.testing.assert_allclose(np.cos(theta - plus), 1.0, atol=1e-12)
        assert np.all(np.sin(beta - theta) < 0)
        other = Robot(p.replace(sigma=(-1, -1, -1)))
        theta_m, beta_m = other.inverse_kinematics(X, zeta)
        np.testing.assert_allclose(np.cos(theta_m - minus), 1.0, atol=1e-12)
        assert np.all(np.sin(beta_m - theta_m) > 0)
        # loop closure: |C - B| = l3 along beta
        A, B, C = K.chain_points(p, X, zeta, theta)
        np.testing.assert_allclose(C - B, p.l3 * u(beta), atol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(B - A, axis=-1), p.l2, atol=1e-13)


def test_ik_at_theta_pi_and_e3_equal_e2(robot):
    # a pose that puts chain 0's B_0 exactly to the left of A_0 (theta_0 = pi): still exact, wrapped to +pi
    p = robot.params
    A0 = p.guide_origins[0]
    B0 = A0 + p.l2 * np.array([-1.0, 0.0])
    # put C_0 at distance l3 from B0 in a direction that keeps sin(beta - theta) < 0
    C0 = B0 + p.l3 * u(np.pi - 0.8)
    alpha = 0.1
    xy = C0 - p.h * u(alpha + p.gamma[0] + np.pi / 2)
    X = np.array([xy[0], xy[1], alpha])
    theta, beta = robot.inverse_kinematics(X, np.zeros(3), on_unreachable="nan")
    assert theta[0] == pytest.approx(np.pi, abs=1e-12)
    assert -np.pi < theta[0] <= np.pi   # e3 - e2 = 0 here: eq. (4) literally divides by zero
    assert np.sin(beta[0] - theta[0]) < 0


def test_velocity_matrices_against_finite_differences(robot, rng):
    p = robot.params
    h = 1e-6
    for _ in range(20):
        X = np.array([*rng.uniform(-0.08, 0.08, 2), rng.uniform(-0.6, 0.6)])
        zeta = rng.uniform(-0.15, 0.15, 3)
        if not _good(robot, X, zeta) or robot.rigidity(X, zeta) < 0.1:
            continue
        A, B = robot.velocity_matrices(X, zeta)
        theta, beta = robot.inverse_kinematics(X, zeta)
        # literal SPEC rows
        g = np.asarray(p.gamma)
        np.testing.assert_allclose(A[:, 2], -p.l3 * p.h * np.cos(beta - g - X[2]), atol=1e-15)
        # d theta / dX and d theta / d zeta by central differences of the IK positions
        dth_dX = np.stack([(robot.inverse_kinematics(X + h * e, zeta)[0] - robot.inverse_kinematics(X - h * e, zeta)[0])
                           / (2 * h) for e in np.eye(3)], axis=-1)
        dth_dz = np.stack([(robot.inverse_kinematics(X, zeta + h * e)[0] - robot.inverse_kinematics(X, zeta - h * e)[0])
                           / (2 * h) for e in np.eye(3)], axis=-1)
        # A dX = B_theta dtheta + B_zeta dzeta, for every direction
        Bt, Bz = B[:, :3], B[:, 3:]
        np.testing.assert_allclose(Bt @ dth_dX, A, atol=1e-8 * np.abs(A).max())
        np.testing.assert_allclose(Bt @ dth_dz, -Bz, atol=1e-8 * np.abs(Bz).max())
        # J = dX/dTheta against central differences of the forward kinematics
        theta, _ = robot.inverse_kinematics(X, zeta)
        J = robot.jacobian(X, zeta)
        Theta = np.concatenate([theta, zeta])
        fk = lambda Th: robot.forward_kinematics(Th[:3], Th[3:], X0=X)  # noqa: E731
        J_fd = np.stack([(fk(Theta + h * e) - fk(Theta - h * e)) / (2 * h) for e in np.eye(6)], axis=-1)
        np.testing.assert_allclose(J, J_fd, atol=1e-7 * np.abs(J).max())


def test_chain_motion_against_time_differences(robot, rng):
    motion = random_motion(rng, T=1.0)
    t = np.array([0.21, 0.5, 0.77])
    X, Xd, Xdd, z, zd, zdd = motion(t)
    cm = robot.chain_motion(X, Xd, Xdd, z, zd, zdd)
    th = lambda tt: np.unwrap(robot.inverse_kinematics(motion(tt)[0], motion(tt)[3])[0], axis=-1)  # noqa: E731
    be = lambda tt: robot.inverse_kinematics(motion(tt)[0], motion(tt)[3])[1]  # noqa: E731
    h = 1e-3
    np.testing.assert_allclose(cm.theta_dot, fd_derivative(th, t, h), rtol=0, atol=1e-9)
    np.testing.assert_allclose(cm.beta_dot, fd_derivative(be, t, h), rtol=0, atol=1e-9)
    thd = lambda tt: robot.chain_motion(*motion(tt)).theta_dot  # noqa: E731
    bed = lambda tt: robot.chain_motion(*motion(tt)).beta_dot  # noqa: E731
    np.testing.assert_allclose(cm.theta_ddot, fd_derivative(thd, t, h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(cm.beta_ddot, fd_derivative(bed, t, h), rtol=0, atol=1e-8)
    # joint velocities agree with the velocity relation A Xd = B Thetadot
    A, B = robot.velocity_matrices(X, z)
    Thd = robot.joint_velocities(X, Xd, z, zd)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", A, Xd), np.einsum("nij,nj->ni", B, Thd), atol=1e-12)


@pytest.mark.parametrize("fn", ["inverse_kinematics", "velocity_matrices", "rigidity", "det_A_hat",
                                "reachability_margin", "jacobian"])
def test_batch_equals_loop(robot, rng, fn):
    X = np.stack([rng.uniform(-0.05, 0.05, 7), rng.uniform(-0.05, 0.05, 7), rng.uniform(-0.5, 0.5, 7)], -1)
    zeta = rng.uniform(-0.05, 0.05, (7, 3))
    f = getattr(robot, fn)
    batch = f(X, zeta)
    batch = batch if isinstance(batch, tuple) else (batch,)
    for k in range(7):
        one = f(X[k], zeta[k])
        one = one if isinstance(one, tuple) else (one,)
        for b, o in zip(batch, one):
            np.testing.assert_allclose(b[k], o, rtol=1e-13, atol=1e-15)
    # f(X[None])[0] == f(X), and broadcasting a single zeta over a batch of poses
    lead = f(X[:1], zeta[:1])
    lead = lead if isinstance(lead, tuple) else (lead,)
    for b, o in zip(batch, lead):
        np.testing.assert_allclose(b[0], o[0], rtol=1e-13, atol=1e-15)
    bx = f(X[None, :, :], zeta[0])
    bx = bx if isinstance(bx, tuple) else (bx,)
    assert bx[0].shape[:2] == (1, 7)


def test_unreachable_names_chain_and_excess(robot):
    with pytest.raises(UnreachableError) as err:
        robot.inverse_kinematics([0.15, 0.15, 0.0], [-0.3, 0.3, 0.3])
    # which chain, and by how much, in the message and as attributes
    assert "chain" in str(err.value) and "off by" in str(err.value)
    assert err.value.chain in (0, 1, 2) and err.value.excess_m > 0
    assert isinstance(err.value, ValueError)
    pr = robot.params
    g = np.asarray(pr.gamma)
    C = np.array([0.15, 0.15]) + pr.h * u(g + np.pi / 2)
    A = pr.a * u(g + np.pi / 2) + np.array([-0.3, 0.3, 0.3])[:, None] * u(g)
    too_far = np.linalg.norm(C - A, axis=-1) - (pr.l2 + pr.l3)          # independent of the model
    assert err.value.chain == int(np.argmax(too_far))
    assert err.value.excess_m == pytest.approx(too_far.max(), abs=1e-12)
    theta, _ = robot.inverse_kinematics([0.15, 0.15, 0.0], [-0.3, 0.3, 0.3], on_unreachable="nan")
    assert np.isnan(theta).all()
    assert not robot.is_reachable([0.15, 0.15, 0.0], [-0.3, 0.3, 0.3])
    assert not robot.is_reachable([0.0, 0.0, 0.0], [0.31, 0.0, 0.0])   # outside the stroke


def test_bad_input_names_the_argument(robot):
    with pytest.raises(InvalidInputError, match="X"):
        robot.rigidity([0.0, np.nan, 0.0], np.zeros(3))
    with pytest.raises(InvalidInputError, match="zeta"):
        robot.rigidity(np.zeros(3), np.zeros(2))
    with pytest.raises(InvalidInputError, match="zeta"):
        robot.rigidity(np.zeros(3), [0.0, np.inf, 0.0])
    with pytest.raises(InvalidInputError, match="broadcast"):
        robot.rigidity(np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(InvalidInputError, match="on_unreachable"):
        robot.inverse_kinematics(np.zeros(3), np.zeros(3), on_unreachable="ignore")


def test_rotate_singular_zeta0_det_changes_sign_near_minus_40_deg(robot):
    alpha = np.deg2rad(np.linspace(-20, -60, 4001))
    X = np.stack([0 * alpha, 0 * alpha, alpha], -1)
    det = robot.det_A_hat(X, np.zeros(3))
    cross = np.where(np.diff(np.sign(det)) != 0)[0]
    assert len(cross) == 1
    assert np.rad2deg(alpha[cross[0]]) == pytest.approx(-40.0, abs=0.5)
    r = robot.rigidity(X, np.zeros(3))
    assert r.min() < 1e-3 and np.all((r >= 0) & (r <= 1))
    # and det(A_hat) equals det(A) / h computed from the SPEC rows directly
    A, _ = robot.velocity_matrices(X[::400], np.zeros(3))
    # (atol: near the crossing det(A_hat) is a difference of terms 1e4 times larger)
    np.testing.assert_allclose(det[::400], np.linalg.det(A) / robot.params.h, rtol=1e-12,
                               atol=1e-12 * np.abs(det).max())


def test_line_singular_zeta0_is_poorly_conditioned_all_along(robot):
    x = np.linspace(-0.15, 0.15, 301)
    X = np.stack([x, 0 * x, np.full_like(x, np.deg2rad(-40))], -1)
    assert np.all(robot.rigidity(X, np.zeros(3)) < 0.05)


def test_rigidity_is_the_inverse_condition_number(robot, rng):
    X = np.array([0.02, -0.01, 0.2])
    zeta = np.array([0.05, -0.02, 0.1])
    A, _ = robot.velocity_matrices(X, zeta)
    A_hat = A @ np.diag([1, 1, 1 / robot.params.h])
    assert robot.rigidity(X, zeta) == pytest.approx(1.0 / np.linalg.cond(A_hat), rel=1e-12)


def test_wrap_angle():
    np.testing.assert_allclose(K.wrap_angle([np.pi, -np.pi, 3 * np.pi, 0.1]), [np.pi, np.pi, np.pi, 0.1])


def test_other_gamma_sets_are_supported():
    p = RobotParams(gamma=(0.1, 2.2, 4.3))
    robot = Robot(p)
    theta, beta = robot.inverse_kinematics([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    A, B, C = K.chain_points(p, np.zeros(3), np.zeros(3), theta)
    np.testing.assert_allclose(np.linalg.norm(C - B, axis=-1), p.l3, atol=1e-13)
