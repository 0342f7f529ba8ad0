"""Independent engines for cross-checking the analytic model: pymunk (required) and MuJoCo (optional).

``PymunkDriver`` is re-exported here; the MuJoCo model lives in :mod:`pkm_env.crosscheck.mujoco_model`
and needs the ``crosscheck`` extra (``pip install "pkm-env[crosscheck]"``).
"""

from .pymunk_model import PymunkDriver

__all__ = ["PymunkDriver"]
