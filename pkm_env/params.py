"""The robot's numbers: one frozen dataclass and its presets (SPEC section 3).

Every number of the physics lives here, never as a literal in the model code. Fields are named after
the paper's symbols; each one's unit is in its comment. Derived quantities are properties.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidInputError

__all__ = ["RobotParams"]

_TWO_PI_3 = 2.0 * math.pi / 3.0


@dataclass(frozen=True)
class RobotParams:
    """Geometry, inertia and limits of a 3PRRR (SPEC section 3, tags P/D/E there).

    Actuator-sized fields (``effort_limits``, ``speed_limits``, friction) are in Theta order
    ``[theta1, theta2, theta3, zeta1, zeta2, zeta3]``.
    """

    # --- geometry (paper Table 1) ---
    h: float = 0.0597                  #: [m] end-effector centre to each C_i
    a: float = 0.2598                  #: [m] origin to each guide (guides tangent to this circle)
    l2: float = 0.191                  #: [m] link A_iB_i
    l3: float = 0.232                  #: [m] link B_iC_i
    gamma: tuple[float, float, float] = (0.0, _TWO_PI_3, 2.0 * _TWO_PI_3)  #: [rad] guide directions
    sigma: tuple[int, int, int] = (1, 1, 1)  #: working modes, +1: sin(beta_i - theta_i) < 0
    zeta_max: float = 0.30             #: [m] stroke is -zeta_max .. +zeta_max
    # --- inertia (estimated) ---
    m1: float = 2.4                    #: [kg] carriage at A_i (holds the theta motor)
    m2: float = 0.26                   #: [kg] link A_iB_i
    m3: float = 0.25                   #: [kg] link B_iC_i
    s2: float = 0.104                  #: [m] A_i to the CoM of link A_iB_i
    s3: float = 0.134                  #: [m] B_i to the CoM of link B_iC_i
    I2: float = 1.5e-3                 #: [kg m^2] link A_iB_i about its CoM
    I3: float = 1.9e-3                 #: [kg m^2] link B_iC_i about its CoM
    mN: float = 0.48                   #: [kg] end-effector
    IN: float = 1.25e-3                #: [kg m^2] end-effector about its centre
    drive_mass_zeta: float = 430.0     #: [kg] rotor + screw inertia reflected to each zeta_i
    drive_inertia_theta: float = 1.0e-3  #: [kg m^2] rotor inertia reflected to each theta_i
    # --- limits, Theta order ---
    effort_limits: tuple[float, ...] = (0.90, 0.90, 0.90, 500.0, 500.0, 500.0)  #: [N m]x3, [N]x3
    speed_limits: tuple[float, ...] = (107.0, 107.0, 107.0, 0.17, 0.17, 0.17)   #: [rad/s]x3, [m/s]x3
    # --- friction on the actuated joints, Theta order (zero: the paper's model) ---
    friction_coulomb: tuple[float, ...] = (0.0,) * 6   #: [N m]x3, [N]x3
    friction_viscous: tuple[float, ...] = (0.0,) * 6   #: [N m s/rad]x3, [N s/m]x3
    # --- the paper's disturbance ---
    disturbance_moment: float = -0.3   #: [N m] moment on alpha in the disturbance study
    name: str = field(default="prototype", compare=False)
    # --- tracking controller (SPEC section 4), Theta order; added last so positional construction holds ---
    #: [N m/rad]x3, [N/m]x3 proportional gains; None: ``J_k (2 pi f)^2`` from the reflected inertias J_k
    kp: tuple[float, ...] | None = None
    #: [N m s/rad]x3, [N s/m]x3 derivative gains; None: ``2 damping J_k (2 pi f)``
    kd: tuple[float, ...] | None = None
    tracking_bandwidth_hz: float = 10.0  #: [Hz] closed-loop natural frequency f used when kp/kd are None
    tracking_damping: float = 1.0        #: [-] damping ratio used when kd is None (1: critical)

    def __post_init__(self):
        """Validate every field; raise :class:`InvalidInputError` naming the field."""
        positive = ["h", "a", "l2", "l3", "zeta_max", "m1", "m2", "m3", "I2", "I3", "mN", "IN"]
        for f in positive:
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError(f"RobotParams.{f} must be a finite number > 0, got {v!r}")
        for f in ["drive_mass_zeta", "drive_inertia_theta"]:
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidInputError(f"RobotParams.{f} must be a finite number >= 0, got {v!r}")
        for f, lo, hi in [("s2", 0.0, self.l2), ("s3", 0.0, self.l3)]:
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and lo <= v <= hi):
                raise InvalidInputError(f"RobotParams.{f} must lie in [{lo}, {hi}] m, got {v!r}")
        if not math.isfinite(self.disturbance_moment):
            raise InvalidInputError(f"RobotParams.disturbance_moment must be finite, got {self.disturbance_moment!r}")
        self._check_tuple("gamma", 3, lambda x: math.isfinite(x), "finite angles in rad")
        self._check_tuple("sigma", 3, lambda x: x in (-1, 1), "each +1 or -1")
        self._check_tuple("effort_limits", 6, lambda x: math.isfinite(x) and x > 0, "finite and > 0")
        self._check_tuple("speed_limits", 6, lambda x: math.isfinite(x) and x > 0, "finite and > 0")
        self._check_tuple("friction_coulomb", 6, lambda x: math.isfinite(x) and x >= 0, "finite and >= 0")
        self._check_tuple("friction_viscous", 6, lambda x: math.isfinite(x) and x >= 0, "finite and >= 0")
        for f in ["kp", "kd"]:
            if getattr(self, f) is not None:
                self._check_tuple(f, 6, lambda x: math.isfinite(x) and x >= 0, "finite and >= 0, or None")
        for f in ["tracking_bandwidth_hz", "tracking_damping"]:
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError(f"RobotParams.{f} must be a finite number > 0, got {v!r}")

    def _check_tuple(self, name, n, ok, what):
        value = getattr(self, name)
        try:
            items = tuple(value)
        except TypeError:
            raise InvalidInputError(f"RobotParams.{name} must be a sequence of {n} values ({what}), "
                                    f"got {value!r}") from None
        if len(items) != n or not all(isinstance(x, (int, float, np.number)) and ok(x) for x in items):
            raise InvalidInputError(f"RobotParams.{name} must be {n} values ({what}), got {value!r}")
        object.__setattr__(self, name, tuple(float(x) if name != "sigma" else int(x) for x in items))

    # ---------------------------------------------------------------- presets
    @classmethod
    def prototype(cls) -> "RobotParams":
        """The EESC-USP prototype of SPEC section 3 (the default)."""
        return cls()

    @classmethod
    def links_only(cls) -> "RobotParams":
        """The paper's pure link model: both reflected drive inertias set to zero."""
        return cls(drive_mass_zeta=0.0, drive_inertia_theta=0.0, name="links_only")

    @classmethod
    def with_friction(cls) -> "RobotParams":
        """The prototype plus estimated Coulomb and viscous friction on the actuated joints (tag E).

        Values are rough estimates for ball-screw tables and planetary gearheads: 15 N and 150 N s/m on
        each zeta, 0.02 N m and 1e-4 N m s/rad on each theta.
        """
        return cls(friction_coulomb=(0.02,) * 3 + (15.0,) * 3,
                   friction_viscous=(1e-4,) * 3 + (150.0,) * 3, name="with_friction")

    PRESETS = ("prototype", "links_only", "with_friction")

    @classmethod
    def preset(cls, name: str) -> "RobotParams":
        """Return the preset called ``name`` (one of :attr:`PRESETS`)."""
        if name not in cls.PRESETS:
            raise InvalidInputError(f"unknown preset {name!r}; valid: {', '.join(cls.PRESETS)}")
        return getattr(cls, name)()

    def replace(self, **changes) -> "RobotParams":
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------- derived (arrays)
    @property
    def gamma_array(self) -> np.ndarray:
        """(3,) [rad] guide directions."""
        return np.asarray(self.gamma, dtype=float)

    @property
    def sigma_array(self) -> np.ndarray:
        """(3,) working modes as floats (+1.0 or -1.0)."""
        return np.asarray(self.sigma, dtype=float)

    @property
    def effort_limit_array(self) -> np.ndarray:
        """(6,) [N m, N m, N m, N, N, N] effort limits in Theta order."""
        return np.asarray(self.effort_limits, dtype=float)

    @property
    def speed_limit_array(self) -> np.ndarray:
        """(6,) [rad/s x3, m/s x3] speed limits in Theta order."""
        return np.asarray(self.speed_limits, dtype=float)

    @property
    def zeta_speed_limit(self) -> float:
        """[m/s] the largest zeta speed allowed (all three are equal in the presets)."""
        return float(min(self.speed_limits[3:]))

    @property
    def guide_origins(self) -> np.ndarray:
        """(3, 2) [m] guide mid-points ``a * u(gamma_i + pi/2)`` (zeta_i = 0 there)."""
        g = self.gamma_array + np.pi / 2
        return self.a * np.stack([np.cos(g), np.sin(g)], axis=-1)

    @property
    def guide_directions(self) -> np.ndarray:
        """(3, 2) unit vectors ``u(gamma_i)`` along which zeta_i grows."""
        g = self.gamma_array
        return np.stack([np.cos(g), np.sin(g)], axis=-1)

    @property
    def reflected_inertia_array(self) -> np.ndarray:
        """(6,) [kg m^2 x3, kg x3] inertia each actuator moves with the other joints held, Theta order.

        theta_i: ``m2 s2^2 + I2 + m3 l2^2 + drive_inertia_theta`` (link 2 about A_i, link 3 as a point mass
        at B_i, the rotor); zeta_i: ``m1 + m2 + m3 + drive_mass_zeta`` (the diagonal of M_i, eq. 10).
        """
        k = self.mass_constants
        return np.array([k["m_tt"]] * 3 + [k["m_zz"]] * 3)

    @property
    def mass_constants(self) -> dict:
        """The chain mass constants of eq. (10) under the project's one set of names [kg, kg m, kg m^2].

        ``m_zz = m1 + m2 + m3 + drive_mass_zeta``, ``m_tt = m2 s2^2 + I2 + m3 l2^2 + drive_inertia_theta``,
        ``m_bb = m3 s3^2 + I3`` (the diagonal of M_i) and the coefficients of its off-diagonal entries
        ``M_zt = c_zt sin(gamma_i - theta_i)``, ``M_zb = c_zb sin(gamma_i - beta_i)``,
        ``M_tb = c_tb cos(theta_i - beta_i)``: ``c_zt = m2 s2 + m3 l2``, ``c_zb = m3 s3``, ``c_tb = m3 l2 s3``.
        """
        return {"m_zz": self.m1 + self.m2 + self.m3 + self.drive_mass_zeta,
                "m_tt": self.m2 * self.s2**2 + self.I2 + self.m3 * self.l2**2 + self.drive_inertia_theta,
                "m_bb": self.m3 * self.s3**2 + self.I3,
                "c_zt": self.m2 * self.s2 + self.m3 * self.l2, "c_zb": self.m3 * self.s3,
                "c_tb": self.m3 * self.l2 * self.s3}

    @property
    def kp_array(self) -> np.ndarray:
        """(6,) [N m/rad x3, N/m x3] tracking gains: ``kp`` or ``J (2 pi f)^2`` (f = tracking_bandwidth_hz)."""
        if self.kp is not None:
            return np.asarray(self.kp, dtype=float)
        return self.reflected_inertia_array * (2.0 * math.pi * self.tracking_bandwidth_hz) ** 2

    @property
    def kd_array(self) -> np.ndarray:
        """(6,) [N m s/rad x3, N s/m x3] tracking gains: ``kd`` or ``2 damping J (2 pi f)``."""
        if self.kd is not None:
            return np.asarray(self.kd, dtype=float)
        return 2.0 * self.tracking_damping * self.reflected_inertia_array * (2.0 * math.pi * self.tracking_bandwidth_hz)
