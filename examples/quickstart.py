"""Quick start: the 3PRRR model in a few calls (run: ``python examples/quickstart.py``).

Evaluates the rigidity of the plain 3RRR (zeta = 0) along the ``rotate-singular`` rotation, finds the
type II singularity where det(A_hat) changes sign, and compares the zeta forces needed by two constant
zeta choices for the same end-effector motion.
"""

import numpy as np

import pkm_env

robot = pkm_env.Robot()
t = np.linspace(0.0, 1.5, 1501)                         # 1 ms samples of a 1.5 s rotation
s = t / 1.5
shape, rate, accel = pkm_env.tasks.quintic(s)           # the time law of every task (SPEC section 5)
rate, accel = rate / 1.5, accel / 1.5**2
d_alpha = np.deg2rad(-40.0)
X = np.stack([0 * s, 0 * s, np.deg2rad(-20.0) + d_alpha * shape], axis=-1)
Xd = np.stack([0 * s, 0 * s, d_alpha * rate], axis=-1)
Xdd = np.stack([0 * s, 0 * s, d_alpha * accel], axis=-1)

for zeta in (np.zeros(3), np.array([0.10, -0.05, 0.02])):
    kappa = robot.rigidity(X, zeta)
    det = robot.det_A_hat(X, zeta)
    tau = robot.inverse_dynamics(X, Xd, Xdd, zeta, np.zeros(3), np.zeros(3))
    ratio = np.abs(tau) / robot.params.effort_limit_array
    crossings = np.rad2deg(X[np.where(np.diff(np.sign(det)) != 0)[0], 2])
    print(f"zeta = {zeta} m: min kappa_inv {kappa.min():.3f}, det(A_hat) sign changes at alpha = "
          f"{np.round(crossings, 1).tolist()} deg, peak effort ratio {np.max(ratio[np.isfinite(ratio)]):.2f}")
