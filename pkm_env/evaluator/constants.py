"""The one constants layout of the evaluator: :class:`RobotConstants`, built from a :class:`RobotParams`.

A ``NamedTuple`` of floats with named fields, so that the numpy backend reads ``kc.l2`` and the numba
backend receives the very same object (numba passes a named tuple of floats by value and resolves the
field names at compile time): no positional constants vectors kept in step by hand.

Names of the mass constants (paper eq. 10, one set for the whole project: :attr:`RobotParams.mass_constants`,
used by :mod:`pkm_env.dynamics` and :mod:`pkm_env._state_dynamics` too):

==========  =============================================  ===========================================
``m_zz``    ``m1 + m2 + m3 + drive_mass_zeta`` [kg]          diagonal zeta_i entry of M_i
``m_tt``    ``m2 s2^2 + I2 + m3 l2^2 + drive_inertia_theta``  diagonal theta_i entry [kg m^2]
``m_bb``    ``m3 s3^2 + I3`` [kg m^2]                        diagonal beta_i entry
``c_zt``    ``m2 s2 + m3 l2`` [kg m]                         ``M_zt = c_zt sin(gamma_i - theta_i)``
``c_zb``    ``m3 s3`` [kg m]                                 ``M_zb = c_zb sin(gamma_i - beta_i)``
``c_tb``    ``m3 l2 s3`` [kg m^2]                            ``M_tb = c_tb cos(theta_i - beta_i)``
==========  =============================================  ===========================================
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from ..params import RobotParams

__all__ = ["RobotConstants", "robot_constants"]


class RobotConstants(NamedTuple):
    """Numbers of one robot arranged for the evaluator (every field a float; chain/Theta index in the name)."""

    # geometry [m], [m^2], [1/m]
    l2: float
    l3: float
    h: float
    l2sq_minus_l3sq: float     #: l2^2 - l3^2 [m^2]
    four_l2sq: float           #: 4 l2^2 [m^2]
    inv_l2: float
    inv_l3: float
    inv_2l2: float
    reach_min: float           #: |l2 - l3| [m], the inner radius of a chain's annulus of reach
    reach_max: float           #: l2 + l3 [m], the outer radius
    zeta_max: float            #: [m] stroke half-length
    # u(gamma_i) and the guide origins a u(gamma_i + pi/2) [m]
    ug0x: float
    ug0y: float
    ug1x: float
    ug1y: float
    ug2x: float
    ug2y: float
    org0x: float
    org0y: float
    org1x: float
    org1y: float
    org2x: float
    org2y: float
    # working modes (+1.0 / -1.0)
    sigma0: float
    sigma1: float
    sigma2: float
    # mass constants (module docstring)
    m_zz: float
    m_tt: float
    m_bb: float
    c_zt: float
    c_zb: float
    c_tb: float
    mN: float
    IN: float
    # friction on the actuated joints, Theta order; ``friction`` 1.0 when any is non-zero
    coulomb0: float
    coulomb1: float
    coulomb2: float
    coulomb3: float
    coulomb4: float
    coulomb5: float
    viscous0: float
    viscous1: float
    viscous2: float
    viscous3: float
    viscous4: float
    viscous5: float
    friction: float
    # 1 / effort limits (Theta order), 1 / theta speed limits, the zeta speed limit [m/s]
    inv_effort0: float
    inv_effort1: float
    inv_effort2: float
    inv_effort3: float
    inv_effort4: float
    inv_effort5: float
    inv_theta_speed0: float
    inv_theta_speed1: float
    inv_theta_speed2: float
    zeta_speed_limit: float

    # ---------------------------------------------------------- numpy views (not used by numba)
    @property
    def ug(self) -> np.ndarray:
        """(3, 2) unit vectors u(gamma_i)."""
        return np.array([[self.ug0x, self.ug0y], [self.ug1x, self.ug1y], [self.ug2x, self.ug2y]])

    def _block(self, first: str, n: int) -> np.ndarray:
        """The ``n`` consecutive fields from ``first`` on, as an array."""
        i = self._fields.index(first)
        return np.array(self[i:i + n])

    @property
    def coulomb(self) -> np.ndarray:
        """(6,) Coulomb friction, Theta order [N m x3, N x3]."""
        return self._block("coulomb0", 6)

    @property
    def viscous(self) -> np.ndarray:
        """(6,) viscous friction, Theta order [N m s/rad x3, N s/m x3]."""
        return self._block("viscous0", 6)

    @property
    def inv_effort_limits(self) -> np.ndarray:
        """(6,) 1 / effort limits, Theta order."""
        return self._block("inv_effort0", 6)

    @property
    def inv_theta_speed_limits(self) -> np.ndarray:
        """(3,) 1 / theta speed limits [s/rad]."""
        return self._block("inv_theta_speed0", 3)


@functools.lru_cache(maxsize=64)
def robot_constants(params: RobotParams) -> RobotConstants:
    """The :class:`RobotConstants` of ``params`` (cached per parameter set)."""
    p = params
    ug = np.exp(1j * p.gamma_array)
    org = p.guide_origins
    coul, visc = (tuple(float(v) for v in x) for x in (p.friction_coulomb, p.friction_viscous))
    inv_lim = tuple(float(v) for v in 1.0 / p.effort_limit_array)
    inv_tlim = tuple(float(v) for v in 1.0 / p.speed_limit_array[:3])
    return RobotConstants(
        p.l2, p.l3, p.h, p.l2**2 - p.l3**2, 4.0 * p.l2**2, 1.0 / p.l2, 1.0 / p.l3, 1.0 / (2.0 * p.l2),
        abs(p.l2 - p.l3), p.l2 + p.l3, p.zeta_max,
        *(float(v) for u in ug for v in (u.real, u.imag)), *(float(v) for v in org.ravel()),
        *(float(s) for s in p.sigma),
        **p.mass_constants, mN=p.mN, IN=p.IN,
        **{f"coulomb{i}": v for i, v in enumerate(coul)}, **{f"viscous{i}": v for i, v in enumerate(visc)},
        friction=1.0 if any(coul) or any(visc) else 0.0,
        **{f"inv_effort{i}": v for i, v in enumerate(inv_lim)},
        **{f"inv_theta_speed{i}": v for i, v in enumerate(inv_tlim)},
        zeta_speed_limit=float(p.zeta_speed_limit))
