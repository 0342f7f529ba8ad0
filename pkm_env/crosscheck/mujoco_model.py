"""The 3PRRR in MuJoCo (optional extra ``crosscheck``): an exact check of the dynamics terms.

Tree: per chain a ``slide`` zeta_i along the guide (carriage ``m1``, ``armature = drive_mass_zeta``) ->
``hinge`` theta_i (link A_iB_i: ``m2``, ``I2``, ``armature = drive_inertia_theta``) -> ``hinge`` (link
B_iC_i: ``m3``, ``I3``) with a site at C_i; the end-effector on ``slide x``, ``slide y``, ``hinge z``.
Bodies carry explicit ``<inertial>`` and no geoms; gravity is zero. The loops are closed by
``<connect site1 site2>`` equalities (stiff ``solref``/``solimp``, though the check below never steps).

MuJoCo's hinge angles are relative to the parent, so its coordinates are ``T q`` with
``beta_mj,i = beta_i - theta_i``; everything else coincides with the project's ``q``.

The "exact" check (physics note, section 2): at a state, ``mj_forward``, then MuJoCo's dense mass matrix
(``mj_fullM``), ``qfrc_bias`` and the loop Jacobian (x, y rows of ``jac(tip_i) - jac(c_i)``) give the
efforts by solving ``[S, J^T] [u; lambda] = M qddot + c`` (S selects the actuated joints). ``mj_inverse``
is not used: for closed loops its soft-constraint inverse is ill-posed.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError

try:
    import mujoco
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("pkm_env.crosscheck.mujoco_model needs MuJoCo: pip install \"pkm-env[crosscheck]\" "
                      "(or pip install \"mujoco>=4.0.1\")") from exc

__all__ = ["mujoco_xml", "MujocoModel", "mujoco_efforts_check", "mujoco_forward_check"]


def _f(*values) -> str:
    return " ".join(repr(float(v)) for v in values)


def mujoco_xml(params, timestep: float = 1e-4) -> str:
    """MJCF text of the mechanism for ``params`` (a :class:`pkm_env.RobotParams`)."""
    p = params
    eps = 1e-9                                   # carriage rotational inertia: irrelevant (it only translates)
    chains = []
    for i in range(3):
        o, d = p.guide_origins[i], p.guide_directions[i]
        chains.append(f"""
    <body name="carriage{i}" pos="{_f(o[0], o[1], 0)}">
      <joint name="zeta{i}" type="slide" axis="{_f(d[0], d[1], 0)}" armature="{_f(p.drive_mass_zeta)}"/>
      <inertial pos="0 0 0" mass="{_f(p.m1)}" diaginertia="{_f(eps, eps, eps)}"/>
      <body name="link2_{i}">
        <joint name="theta{i}" type="hinge" axis="0 0 1" armature="{_f(p.drive_inertia_theta)}"/>
        <inertial pos="{_f(p.s2, 0, 0)}" mass="{_f(p.m2)}" diaginertia="{_f(p.I2, p.I2, p.I2)}"/>
        <body name="link3_{i}" pos="{_f(p.l2, 0, 0)}">
          <joint name="beta{i}" type="hinge" axis="0 0 1"/>
          <inertial pos="{_f(p.s3, 0, 0)}" mass="{_f(p.m3)}" diaginertia="{_f(p.I3, p.I3, p.I3)}"/>
          <site name="tip{i}" pos="{_f(p.l3, 0, 0)}"/>
        </body>
      </body>
    </body>""")
    g = p.gamma_array
    sites = "".join(f'\n      <site name="c{i}" pos="{_f(-p.h * np.sin(g[i]), p.h * np.cos(g[i]), 0)}"/>'
                    for i in range(3))
    connects = "".join(f'\n    <connect site1="tip{i}" site2="c{i}" solref="{_f(2 * timestep, 1)}" '
                       f'solimp="0.9999 0.9999 0.001 0.5 2"/>' for i in range(3))
    return f"""<mujoco model="3PRRR">
  <option timestep="{_f(timestep)}" gravity="0 0 0" integrator="RK4" jacobian="dense"/>
  <worldbody>{''.join(chains)}
    <body name="platform">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="alpha" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{_f(p.mN)}" diaginertia="{_f(p.IN, p.IN, p.IN)}"/>{sites}
    </body>
  </worldbody>
  <equality>{connects}
  </equality>
</mujoco>
"""


class MujocoModel:
    """A compiled MuJoCo model of ``robot`` with the map between MuJoCo's and the project's coordinates."""

    def __init__(self, robot):
        self.robot = robot
        self.model = mujoco.MjModel.from_xml_string(mujoco_xml(robot.params))
        self.data = mujoco.MjData(self.model)
        if self.model.nq != 12 or self.model.nv != 12:
            raise RuntimeError(f"unexpected MuJoCo model size nq={self.model.nq}, nv={self.model.nv}")
        T = np.eye(12)
        for i in range(3):
            T[3 * i + 2, 3 * i + 1] = -1.0           # beta_mj = beta - theta
        self.T = T
        names = [f"theta{i}" for i in range(3)] + [f"zeta{i}" for i in range(3)]
        self.actuated = np.array([self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n)]
                                  for n in names])
        self.tips = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"tip{i}") for i in range(3)]
        self.cs = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"c{i}") for i in range(3)]

    def terms(self, q, qdot):
        """MuJoCo's ``M`` (12, 12), ``c`` (12,) and loop Jacobian ``J`` (6, 12), in MuJoCo's coordinates."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        if q.shape != (12,) or qdot.shape != (12,):
            raise InvalidInputError(f"q, qdot: expected shape (12,), got {q.shape}, {qdot.shape}")
        m, d = self.model, self.data
        d.qpos[:] = self.T @ q
        d.qvel[:] = self.T @ qdot
        mujoco.mj_forward(m, d)
        M = np.zeros((12, 12))
        mujoco.mj_fullM(m, d, M)
        J = np.zeros((6, 12))
        jt, jc = np.zeros((3, 12)), np.zeros((3, 12))
        for i in range(3):
            mujoco.mj_jacSite(m, d, jt, None, self.tips[i])
            mujoco.mj_jacSite(m, d, jc, None, self.cs[i])
            J[2 * i:2 * i + 2] = (jt - jc)[:2]
        return M, d.qfrc_bias.copy(), J

    def efforts(self, q, qdot, qddot):
        """Efforts (6,) in Theta order solved from MuJoCo's own terms at a consistent state."""
        M, c, J = self.terms(q, qdot)
        S = np.zeros((12, 6))
        S[self.actuated, np.arange(6)] = 1.0
        sol = np.linalg.solve(np.concatenate([S, J.T], axis=1), M @ (self.T @ np.asarray(qddot, dtype=float)) + c)
        return sol[:6]


def mujoco_efforts_check(robot, *, n_states: int = 50, seed: int = 0) -> dict:
    """Analytic inverse dynamics vs the efforts solved from MuJoCo at random consistent states.

    States: poses within 40 mm / 0.5 rad of the centre, zeta within 0.1 m, random rates and accelerations
    (rejected when kappa_inv < 0.2). Returns ``max_rel_error`` (per state ``max|du| / max|u|``, worst state),
    ``mass_matrix_error`` and ``bias_error`` (relative, MuJoCo's terms mapped with T against the project's).
    """
    rng = np.random.default_rng(seed)
    mj = MujocoModel(robot)
    rel, m_err, b_err = [], [], []
    while len(rel) < n_states:
        X = np.array([*rng.uniform(-0.04, 0.04, 2), rng.uniform(-0.5, 0.5)])
        zeta = rng.uniform(-0.1, 0.1, 3)
        if not robot.is_reachable(X, zeta) or robot.rigidity(X, zeta) < 0.2:
            continue
        q, qd, qdd = robot.full_coordinates(X, rng.normal(0, 0.2, 3) * [1, 1, 5], rng.normal(0, 2, 3) * [1, 1, 10],
                                            zeta, rng.normal(0, 0.1, 3), rng.normal(0, 1, 3))
        u_ref, _ = robot.inverse_dynamics_q(q, qd, qdd)
        u = mj.efforts(q, qd, qdd)
        rel.append(np.abs(u - u_ref).max() / np.abs(u_ref).max())
        M, c, _ = mj.terms(q, qd)
        M_abs, c_abs = mj.T.T @ M @ mj.T, mj.T.T @ c
        M_ref, b_ref = robot.mass_matrix(q), robot.bias(q, qd)
        m_err.append(np.abs(M_abs - M_ref).max() / np.abs(M_ref).max())
        b_err.append(np.abs(c_abs - b_ref).max() / max(np.abs(b_ref).max(), 1e-300))
    return {"max_rel_error": float(max(rel)), "mass_matrix_error": float(max(m_err)),
            "bias_error": float(max(b_err)), "n_states": n_states}


def mujoco_forward_check(robot, motion, *, duration: float = 0.5, dt: float = 1e-4) -> dict:
    """MuJoCo (RK4, stiff connects) under the analytic efforts of ``motion`` vs the motion itself.

    ``motion(t) -> (X, Xdot, Xddot, zeta, zetadot, zetaddot)`` must start at rest; the effort of each RK4
    step is held at its midpoint ``t_k + dt/2`` as ``qfrc_applied``. Returns ``position_error_um``,
    ``angle_error_urad`` and ``loop_residual_m`` (max over the run).
    """
    mj = MujocoModel(robot)
    m, d = mj.model, mj.data
    m.opt.timestep = dt
    n = int(round(duration / dt))
    t = dt * np.arange(n + 1)
    q, qd, _ = robot.full_coordinates(*motion(t))
    u_mid = robot.inverse_dynamics(*motion(t[:-1] + 0.5 * dt))
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = mj.T @ q[0], mj.T @ qd[0]
    q_mj = np.zeros((n, 12))
    for k in range(n):
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[mj.actuated] = u_mid[k]
        mujoco.mj_step(m, d)
        q_mj[k] = d.qpos
    q_sim = np.linalg.solve(mj.T, q_mj.T).T
    err = q_sim - q[1:]
    return {"position_error_um": 1e6 * float(np.hypot(err[:, 9], err[:, 10]).max()),
            "angle_error_urad": 1e6 * float(np.abs(err[:, 11]).max()),
            "loop_residual_m": float(np.abs(robot.constraints(q_sim)).max())}
