"""Model error: the true robot of an episode, drawn around the nominal parameters (SPEC section 3).

The planners, the acceleration mode's admissible interval, the shield and the verified fallback use the
nominal :class:`~pkm_env.params.RobotParams`; with ``model_error`` the env integrates and scores each
episode on a *true* robot drawn by :func:`sample_robot`, as the paper's prototype only has identified
(approximate) parameters (Vieira et al. 2017). Geometry and limits are exact; the dynamics are not.

Parameter groups and their distribution, for a relative spread ``s`` of the group (``u ~ U(-1, 1)`` and
``v ~ U(0, 1)``, one independent draw per field):

=================  ===========================================  ==========================================
group              fields                                       true value
=================  ===========================================  ==========================================
``drive``          ``drive_mass_zeta``, ``drive_inertia_theta``  nominal x (1 + s u), needs s < 1
``links``          ``m1, m2, m3, I2, I3``                        nominal x (1 + s u), needs s < 1
``end_effector``   ``mN, IN``                                    nominal x (1 + s u), needs s < 1
``payload``        ``mN, IN`` (after ``end_effector``)           x (1 + s v): an unknown load, never lighter
``friction``       ``friction_coulomb``, ``friction_viscous``     nominal x (1 + s u) + s v x reference
=================  ===========================================  ==========================================

``reference`` is :meth:`RobotParams.with_friction`'s estimate (15 N and 150 N s/m per zeta axis), so that
the frictionless prototype gains up to ``s`` times that friction. A float ``model_error`` sets every group
to that spread. The draws are made in the order of :data:`MODEL_ERROR_GROUPS` whatever the spreads, so a
seed draws the same factors for a group whichever other groups are perturbed, and a spread of 0 gives the
nominal value bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from numbers import Integral, Real

import numpy as np

from .errors import InvalidInputError
from .params import RobotParams

__all__ = ["MODEL_ERROR_GROUPS", "check_model_error", "sample_robot", "check_robot_seed"]

#: the parameter groups of a model error and their fields, in draw order
MODEL_ERROR_GROUPS = {
    "drive": ("drive_mass_zeta", "drive_inertia_theta"),
    "links": ("m1", "m2", "m3", "I2", "I3"),
    "end_effector": ("mN", "IN"),
    "payload": ("mN", "IN"),
    "friction": ("friction_coulomb", "friction_viscous"),
}
#: groups whose factor is 1 + s u: a spread of 1 or more could make a mass non-positive
_SYMMETRIC_MASS = ("drive", "links", "end_effector")
_REFERENCE = RobotParams.with_friction()


def check_model_error(model_error) -> dict | None:
    """``{group: spread}`` for every group of :data:`MODEL_ERROR_GROUPS` (0 where not named), or None.

    ``model_error``: None (the nominal robot), a float spread for every group, or a mapping of some
    groups to their spreads. Raises :class:`InvalidInputError` for an unknown group, a spread that is
    negative or not finite, or one >= 1 in a group where it could make a mass non-positive.
    """
    if model_error is None:
        return None
    if isinstance(model_error, Real) and not isinstance(model_error, bool):
        spreads = dict.fromkeys(MODEL_ERROR_GROUPS, float(model_error))
    elif isinstance(model_error, dict):
        unknown = sorted(set(model_error) - set(MODEL_ERROR_GROUPS), key=str)
        if unknown:
            raise InvalidInputError(f"model_error: unknown parameter group {unknown[0]!r}; valid: "
                                    f"{', '.join(MODEL_ERROR_GROUPS)}")
        spreads = dict.fromkeys(MODEL_ERROR_GROUPS, 0.0)
        for group, s in model_error.items():
            if not isinstance(s, Real) or isinstance(s, bool):
                raise InvalidInputError(f"model_error[{group!r}] must be a number >= 0, got {s!r}")
            spreads[group] = float(s)
    else:
        raise InvalidInputError(f"model_error must be None, a number >= 0 or a mapping of groups "
                                f"({', '.join(MODEL_ERROR_GROUPS)}) to numbers >= 0, got {model_error!r}")
    for group, s in spreads.items():
        if not (math.isfinite(s) and s >= 0.0):
            raise InvalidInputError(f"model_error[{group!r}] must be a finite relative spread >= 0, got {s!r}")
        if group in _SYMMETRIC_MASS and s >= 1.0:
            raise InvalidInputError(f"model_error[{group!r}] must be < 1 (a relative spread of {s!r} could make "
                                    f"{', '.join(MODEL_ERROR_GROUPS[group])} non-positive)")
    return spreads


def check_robot_seed(seed) -> int:
    """``seed`` as an int >= 0, or :class:`InvalidInputError` naming ``robot_seed``."""
    if not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0:
        raise InvalidInputError(f"robot_seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def sample_robot(params: RobotParams, model_error, seed: int) -> RobotParams:
    """The true robot drawn around ``params`` with the spreads ``model_error`` (see the module docstring).

    ``seed``: an integer >= 0; the same seed and spreads give the same robot. Its ``name`` is
    ``"<nominal name>~<seed>"``. ``model_error`` None returns ``params`` itself.
    """
    spreads = check_model_error(model_error)
    seed = check_robot_seed(seed)
    if spreads is None:
        return params
    rng = np.random.default_rng(seed)
    values = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    for group, fields in MODEL_ERROR_GROUPS.items():
        s = spreads[group]
        for name in fields:
            if group == "friction":
                nominal = np.asarray(values[name], dtype=float)
                u, v = rng.uniform(-1.0, 1.0, 6), rng.uniform(0.0, 1.0, 6)
                values[name] = tuple(float(x) for x in nominal * (1.0 + s * u) + s * v
                                     * np.asarray(getattr(_REFERENCE, name)))
            elif group == "payload":
                values[name] = float(values[name] * (1.0 + s * rng.uniform(0.0, 1.0)))
            else:
                values[name] = float(values[name] * (1.0 + s * rng.uniform(-1.0, 1.0)))
    values["name"] = f"{params.name}~{seed}"
    return RobotParams(**values)
