"""``Robot``: a thin facade that binds one :class:`RobotParams` to the model functions.

The physics lives in :mod:`pkm_env.kinematics` and :mod:`pkm_env.dynamics` as pure functions of the
parameters; this class only saves passing ``params`` around. Shapes and units are documented there.
"""

from __future__ import annotations

import numpy as np

from . import dynamics as _dyn
from . import kinematics as _kin
from . import simulation as _sim
from .errors import InvalidInputError
from .params import RobotParams

__all__ = ["Robot"]


class Robot:
    """The 3PRRR model: ``Robot()`` is the prototype of SPEC section 3, ``Robot(params)`` any other.

    Parameters
    ----------
    params : RobotParams or str, optional
        A parameters object or a preset name (``"prototype"``, ``"links_only"``, ``"with_friction"``).

    """

    def __init__(self, params: RobotParams | str | None = None):
        if params is None:
            params = RobotParams.prototype()
        elif isinstance(params, str):
            params = RobotParams.preset(params)
        elif not isinstance(params, RobotParams):
            raise InvalidInputError(f"params must be a RobotParams or a preset name, got {type(params).__name__}")
        self.params = params

    def __repr__(self) -> str:
        return f"Robot(params=RobotParams.{self.params.name}())" if self.params.name in RobotParams.PRESETS \
            else f"Robot({self.params!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Robot) and other.params == self.params

    def __hash__(self) -> int:
        return hash(self.params)

    # ------------------------------------------------------------- kinematics
    def inverse_kinematics(self, X, zeta, *, on_unreachable: str = "raise"):
        """``theta, beta`` (..., 3) [rad] for pose X (..., 3) and zeta (..., 3); see kinematics."""
        return _kin.inverse_kinematics(self.params, X, zeta, on_unreachable=on_unreachable)

    def forward_kinematics(self, theta, zeta, X0=None, **kwargs):
        """Pose X (..., 3) from theta, zeta (..., 3) by Newton from ``X0``."""
        return _kin.forward_kinematics(self.params, theta, zeta, X0, **kwargs)

    def reachability_margin(self, X, zeta):
        """(..., 3) [m] per-chain distance from the edge of reach (>= 0: reachable)."""
        return _kin.reachability_margin(self.params, X, zeta)

    def is_reachable(self, X, zeta):
        """(...) bool: every chain closes and zeta is within the stroke."""
        return _kin.is_reachable(self.params, X, zeta)

    def velocity_matrices(self, X, zeta):
        """``A`` (..., 3, 3) and ``B`` (..., 3, 6) of eq. (6)."""
        return _kin.velocity_matrices(self.params, X, zeta)

    def jacobian(self, X, zeta):
        """``J = A^-1 B`` (..., 3, 6) of eq. (7)."""
        return _kin.jacobian(self.params, X, zeta)

    def rigidity(self, X, zeta):
        """``kappa_inv`` (...) in [0, 1] of SPEC section 2."""
        return _kin.rigidity(self.params, X, zeta)

    def det_A_hat(self, X, zeta):
        """Signed ``det(A_hat)`` (...) [m^5]; its sign change marks a type II singularity crossing."""
        return _kin.det_A_hat(self.params, X, zeta)

    def chain_motion(self, X, Xdot, Xddot, zeta, zetadot, zetaddot):
        """Chain angles and their two derivatives (a :class:`kinematics.ChainMotion`)."""
        return _kin.chain_motion(self.params, X, Xdot, Xddot, zeta, zetadot, zetaddot)

    def joint_velocities(self, X, Xdot, zeta, zetadot):
        """Thetadot (..., 6) [rad/s x3, m/s x3] in Theta order from Xdot and zetadot."""
        zeros = np.zeros(3)
        cm = _kin.chain_motion(self.params, X, Xdot, zeros, zeta, zetadot, zeros)
        zd = np.broadcast_to(np.asarray(zetadot, dtype=float), cm.theta_dot.shape)
        return np.concatenate([cm.theta_dot, zd], axis=-1)

    def full_coordinates(self, X, Xdot, Xddot, zeta, zetadot, zetaddot):
        """``q, qdot, qddot`` (..., 12) of the DAE from the end-effector and zeta motion."""
        return _kin.full_coordinates(self.params, X, Xdot, Xddot, zeta, zetadot, zetaddot)

    # --------------------------------------------------------------- dynamics
    def mass_matrix(self, q):
        """M(q) (..., 12, 12) of eq. (13), drive inertias included."""
        return _dyn.mass_matrix(self.params, q)

    def constraints(self, q):
        """g(q) (..., 6) [m] of eq. (14)."""
        return _dyn.constraints(self.params, q)

    def constraint_jacobian(self, q):
        """G(q) = dg/dq (..., 6, 12)."""
        return _dyn.constraint_jacobian(self.params, q)

    def bias(self, q, qdot):
        """b(q, qdot) (..., 12) of eq. (17)."""
        return _dyn.bias(self.params, q, qdot)

    def dynamics_terms(self, q, qdot):
        """``DynamicsTerms(M, g, G, b)`` at (q, qdot)."""
        return _dyn.dynamics_terms(self.params, q, qdot)

    def kinetic_energy(self, q, qdot):
        """T (...) [J] of eq. (12)."""
        return _dyn.kinetic_energy(self.params, q, qdot)

    def inverse_dynamics(self, X, Xdot, Xddot, zeta, zetadot, zetaddot, wrench=None, **kwargs):
        """Efforts (..., 6) in Theta order [N m x3, N x3]; see :func:`dynamics.inverse_dynamics`."""
        return _dyn.inverse_dynamics(self.params, X, Xdot, Xddot, zeta, zetadot, zetaddot, wrench, **kwargs)

    def inverse_dynamics_q(self, q, qdot, qddot, wrench=None):
        """``(efforts, lambda)`` by eq. (18) in full coordinates."""
        return _dyn.inverse_dynamics_q(self.params, q, qdot, qddot, wrench)

    # ------------------------------------------------------------ simulation
    def consistent_state(self, X, zeta, Xdot=None, zetadot=None):
        """``(q0, qdot0)`` (12,) each on g = 0, G qdot = 0; see :func:`simulation.consistent_state`."""
        return _sim.consistent_state(self.params, X, zeta, Xdot, zetadot)

    def forward_dynamics(self, t, q0, qdot0, efforts, wrench=None, **kwargs):
        """Simulate under ``efforts(t, q, qdot) -> (6,)``; a :class:`simulation.Trajectory`.

        See :func:`simulation.forward_dynamics` (RK4 with projection, singularity events).
        """
        return _sim.forward_dynamics(self.params, t, q0, qdot0, efforts, wrench, **kwargs)
