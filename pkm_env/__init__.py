"""pkm-env: the kinematically redundant 3PRRR parallel robot as a model, planners and a Gymnasium env.

>>> import pkm_env
>>> robot = pkm_env.Robot()                 # the prototype (SPEC section 3)
>>> theta, beta = robot.inverse_kinematics([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
"""

from __future__ import annotations

from .errors import ConvergenceError, InvalidInputError, SingularityError, UnreachableError
from .params import RobotParams
from .robot import Robot
from .tasks import TASK_IDS, make_task

__version__ = "0.1.0"

__all__ = ["Robot", "RobotParams", "UnreachableError", "InvalidInputError", "ConvergenceError",
           "SingularityError", "__version__", "make_task", "TASK_IDS"]

from .envs import register_envs as _register_envs  # noqa: E402

_register_envs()  # pkm_env/Redundant3PRRR-v0 (idempotent)
