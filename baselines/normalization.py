"""Observation normalisation saved beside every policy (the same arithmetic as SB3's ``VecNormalize``).

``normalize(obs) = clip((obs - mean) / sqrt(var + epsilon), -clip, +clip)``, so statistics fitted here on
demonstrations can be handed to a ``VecNormalize`` for RL fine-tuning and back, without a conversion.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .errors import CheckpointError

__all__ = ["ObsNormalizer"]


@dataclass(frozen=True, eq=False)
class ObsNormalizer:
    """Affine observation normalisation with clipping.

    Attributes
    ----------
    mean, var : (D,) ndarray
        Per-index mean and variance of the observations (observation units).
    clip : float
        Bound of the normalised values.
    epsilon : float
        Added to the variance, as in SB3's ``VecNormalize``.

    """

    mean: np.ndarray
    var: np.ndarray
    clip: float = 10.0
    epsilon: float = 1e-8

    @classmethod
    def fit(cls, observations, *, min_std: float = 1e-3, clip: float = 10.0) -> ObsNormalizer:
        """Statistics of ``observations`` (N, D); a variance below ``min_std**2`` is raised to it."""
        obs = np.asarray(observations, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[0] < 2 or not np.all(np.isfinite(obs)):
            raise ValueError(f"observations: need a finite (N >= 2, D) array, got shape {obs.shape}")
        var = np.maximum(obs.var(axis=0), min_std**2)
        return cls(obs.mean(axis=0), var, float(clip))

    @classmethod
    def identity(cls, dim: int) -> ObsNormalizer:
        """No normalisation for a ``dim``-sized observation (mean 0, variance 1 - epsilon)."""
        return cls(np.zeros(dim), np.full(dim, 1.0 - 1e-8), np.inf)

    @property
    def dim(self) -> int:
        """Observation size D."""
        return int(self.mean.shape[0])

    def normalize(self, obs) -> np.ndarray:
        """(..., D) observations -> (..., D) float32 normalised observations."""
        obs = np.asarray(obs, dtype=np.float64)
        z = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    @cached_property
    def float64_stats(self) -> tuple:
        """``(mean (D,), std (D,), clip)`` as float64 with ``std = sqrt(var + epsilon)`` (computed once)."""
        return (np.ascontiguousarray(self.mean, np.float64), np.sqrt(np.asarray(self.var, np.float64) + self.epsilon),
                float(self.clip))

    def save(self, path) -> None:
        """Write the statistics to ``path`` (.npz)."""
        np.savez(Path(path), mean=self.mean, var=self.var, clip=self.clip, epsilon=self.epsilon)

    @classmethod
    def load(cls, path) -> ObsNormalizer:
        """Read statistics written by :meth:`save`; :class:`CheckpointError` if missing or corrupt."""
        path = Path(path)
        if not path.is_file():
            raise CheckpointError(f"observation normalisation file {str(path)!r} is missing")
        try:
            with np.load(path) as f:
                out = cls(np.array(f["mean"], float), np.array(f["var"], float), float(f["clip"]),
                          float(f["epsilon"]))
        except Exception as exc:  # zipfile.BadZipFile, KeyError, ValueError, OSError ...
            raise CheckpointError(f"observation normalisation file {str(path)!r} is corrupt: {exc}") from exc
        if out.mean.ndim != 1 or out.mean.shape != out.var.shape or not np.all(np.isfinite(out.mean)):
            raise CheckpointError(f"observation normalisation file {str(path)!r} holds inconsistent statistics")
        return out

    @classmethod
    def from_vecnormalize(cls, vec_normalize) -> ObsNormalizer:
        """The statistics of an SB3 ``VecNormalize`` (its ``obs_rms``, ``clip_obs`` and ``epsilon``)."""
        rms = vec_normalize.obs_rms
        return cls(np.array(rms.mean, float), np.array(rms.var, float), float(vec_normalize.clip_obs),
                   float(vec_normalize.epsilon))

    def to_vecnormalize(self, vec_normalize) -> None:
        """Copy these statistics into an SB3 ``VecNormalize`` (in place)."""
        if vec_normalize.obs_rms.mean.shape != self.mean.shape:
            raise ValueError(f"normaliser size {self.dim} does not match the VecNormalize's "
                             f"{vec_normalize.obs_rms.mean.shape}")
        vec_normalize.obs_rms.mean = self.mean.copy()
        vec_normalize.obs_rms.var = self.var.copy()
        vec_normalize.obs_rms.count = 1e6
        vec_normalize.clip_obs = self.clip
        vec_normalize.epsilon = self.epsilon
