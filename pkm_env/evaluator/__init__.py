"""The evaluator: the robot at a batch of samples, one physics with two backends (issue 11).

Inputs: poses, rates and accelerations of X and zeta. Outputs: chain angles, ``A`` and ``B`` of eq. (6),
the rigidity ``kappa_inv``, the sign of ``det(A_hat)``, the reach margins and the actuator efforts with
friction. Everything in the project that needs these quantities calls one of the two backends:

* :mod:`pkm_env.evaluator.numpy_backend` (the reference, broadcasting; built from the model's building
  blocks in :mod:`pkm_env.kinematics` / :mod:`pkm_env.dynamics`);
* :mod:`pkm_env.evaluator.numba_backend` (optional ``fast`` extra): the same equations for one sample as
  ``inline="always"`` scalar code, trig-free, fused into the compiled kernels (env step, shield, start search).

API
---
``robot_constants(params) -> RobotConstants``
    The one constants layout: a NamedTuple of floats with named fields (``l2``, ``m_zz``, ``c_zt``,
    ``ug0x``, ``coulomb3``, ``inv_effort5``, ...), cached per :class:`RobotParams`; passed as is to the
    numba functions (``kc``).
``evaluate(params, X, Xd, Xdd, zeta, zd, zdd, *, matrices=False) -> Evaluation``
    numpy: ``efforts (..., 6)`` (inf if singular, NaN if unreachable), ``reachable``, ``kappa``, ``det``
    (det(A_hat) / l3^3), ``margin (..., 3)``, ``theta``, ``beta``, ``theta_dot``, and ``A``, ``B`` on request.
``chain_angles(params, X, zeta) -> ChainAngles``, ``a_hat_columns(params, X, beta)``
    numpy: ``theta``, ``beta``, ``margin``, ``reachable`` without the dynamics; the columns of ``A_hat / l3``.
``kappa_det(params, X, beta) -> (kappa, det)``
    numpy: kappa_inv and det(A_hat) / l3^3 from the pose and the passive angles (the simulation, the figures).
``rigidity_sign(params, X, zeta, *, mask_stroke=True) -> (kappa, sign)``
    numpy: kappa_inv and sign of det(A_hat), 0 where unreachable (the random-task start search).
``quintic(tau)``, ``quintic_path(X_start, dX, duration, t)``
    numpy: the quintic time law of the tasks (SPEC 5).
``numba_backend.sample(kc, px, py, ex, ey, xd0..2, xdd0..2, z0..2, zd0..2, a0..2)``
    numba, one sample: ``reach, kappa, detR, singular, tau1..3, F1..3, thetadot1..3, |rho_i|^2 x3``.
``numba_backend.sample_rigidity(kc, px, py, alpha, z0, z1, z2) -> (reach, kappa, detR)``
    numba, one sample at rest (the compiled start search).
``numba_backend.quintic_nb(tau)``, ``sgn``, ``rotate``, ``cos_acos_3``, ``effort_ratio_peak``, ``FM``
    numba helpers (all ``inline="always"``).
``cache.guard(module_name, dispatchers)``
    call after defining ``cache=True`` kernels that inline the numba backend (keeps numba's cache fresh).

Both backends are checked against each other on random states (``tests/pkm_env/test_evaluator.py``).
"""

from __future__ import annotations

from .constants import RobotConstants, robot_constants
from .numpy_backend import (
           ChainAngles,
           Evaluation,
           a_hat_columns,
           chain_angles,
           evaluate,
           kappa_det,
           quintic,
           quintic_path,
           rigidity_sign,
)

__all__ = ["RobotConstants", "robot_constants", "Evaluation", "evaluate", "ChainAngles", "chain_angles",
           "kappa_det", "a_hat_columns", "rigidity_sign", "quintic", "quintic_path"]
