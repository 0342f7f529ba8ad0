"""The tracking expert of DAgger: labels for any state near a demonstrated motion (:mod:`baselines.dagger`).

A critically damped second-order tracking law around a reference motion ``zeta_ref, v_ref`` at the control
instants: the demonstration's (:func:`baselines.dagger.tracking_experts`) or a fresh plan's
(:mod:`baselines.replanning_expert`).
"""

from __future__ import annotations

import numpy as np

from .acceleration_labels import AccelerationLabeler

__all__ = ["TrackingExpert"]


class TrackingExpert:
    """Labels for any state along one demonstrated task (see the module docstring).

    zeta_ref, v_ref : (N+1, 3) ndarray [m], [m/s] at the control instants t_k = k dt.
    dt [s], tau [s] (> dt), zeta_max [m] and v_max [m/s]: the env's scales.
    """

    def __init__(self, zeta_ref, v_ref, *, dt: float, tau: float, zeta_max: float, v_max: float):
        if not tau > dt:
            raise ValueError(f"tau must exceed dt = {dt} s, got {tau!r}")
        self.zeta_ref, self.v_ref = np.asarray(zeta_ref, float), np.asarray(v_ref, float)
        self.dt, self.tau, self.zeta_max, self.v_max = dt, tau, zeta_max, v_max

    @classmethod
    def from_observations(cls, observations, *, dt: float, tau: float, zeta_max: float, v_max: float):
        """From a clean demonstration's observations (N+1, 32): zeta = obs[:, 0:3] zeta_max, v = obs[:, 3:6] v_max."""
        obs = np.asarray(observations, float)
        return cls(obs[:, 0:3] * zeta_max, obs[:, 3:6] * v_max, dt=dt, tau=tau, zeta_max=zeta_max, v_max=v_max)

    def __len__(self) -> int:
        return self.zeta_ref.shape[0] - 1

    def acceleration(self, k, obs) -> np.ndarray:
        """The tracking law's zeta acceleration (..., 3) [m/s^2] at step(s) ``k`` for the observation(s) ``obs``.

        k : int or (...) int array; obs : (..., 32).
        """
        k0 = np.minimum(np.asarray(k), len(self) - 1)
        obs = np.asarray(obs, float)
        zeta = obs[..., 0:3] * self.zeta_max
        v0 = obs[..., 3:6] * self.v_max
        a_ref = (self.v_ref[k0 + 1] - self.v_ref[k0]) / self.dt
        w = 2.0 / self.tau
        return a_ref + 2.0 * w * (self.v_ref[k0] - v0) + w * w * (self.zeta_ref[k0] - zeta)

    def label(self, k: int, obs) -> np.ndarray:
        """The expert action (3,) float32 at step ``k`` for the observation ``obs`` (32,).

        A critically damped second-order tracking law with natural frequency ``omega = 2 / tau``: the
        reference's acceleration plus PD feedback on the velocity and position errors,
        ``v1 = v0 + dt (a_ref + 2 omega (v_ref_k - v0) + omega^2 (zeta_ref_k - zeta))``, so that the
        commanded velocity changes smoothly (a first-order law on position alone would demand a velocity
        jump, i.e. a large force on the 430 kg drive mass, whenever ``v0`` is off the reference).
        """
        v0 = np.asarray(obs[3:6], float) * self.v_max
        return np.clip((v0 + self.dt * self.acceleration(k, obs)) / self.v_max, -1.0, 1.0).astype(np.float32)

    def acceleration_label(self, labeler: AccelerationLabeler, task, k, obs):
        """``action_mode="acceleration"``: the :class:`~baselines.acceleration_labels.Label` at step(s) ``k``.

        ``labeler`` is the env's (robot and ``dt``), ``task`` the episode's :class:`pkm_env.tasks.Task`;
        ``k`` int or (...) int array, ``obs`` (..., 32) (one episode's steps at once: one batched call).
        """
        obs = np.asarray(obs, float)
        zeta = obs[..., 0:3] * self.zeta_max
        v0 = obs[..., 3:6] * self.v_max
        return labeler.label(self.acceleration(k, obs), task, k, zeta, v0)
