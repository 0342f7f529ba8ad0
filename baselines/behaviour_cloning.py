"""Behaviour cloning of an SB3 policy from demonstrations (written here: ``imitation`` needs Gymnasium 0.29).

The SB3 maintainers' recipe (SB3 #27): supervised learning on ``model.policy``.

- PPO/A2C (``ActorCriticPolicy``): mean-squared error between the Gaussian's mean and the expert action
  (the deterministic action), plus, optionally, a regression of the value head on the demonstrations'
  discounted returns so that a PPO fine-tuning starts with a sensible critic.
- SAC/TD3: mean-squared error between ``actor(obs, deterministic=True)`` and the expert action scaled by
  ``policy.scale_action``.

Observations are normalised with an :class:`~baselines.normalization.ObsNormalizer` fitted on the
demonstrations; the same statistics are saved beside the policy and used at every ``predict``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import require
from .normalization import ObsNormalizer

__all__ = ["BCResult", "behaviour_cloning", "discounted_returns"]


@dataclass
class BCResult:
    """Learning curve of :func:`behaviour_cloning`.

    Attributes
    ----------
    train_loss, validation_loss : list of float
        Mean action MSE (dimensionless, actions in [-1, 1]) per epoch, on the training and held-back parts.
    value_loss : list of float
        Value-head MSE per epoch (PPO only; empty otherwise).
    epochs : int
    n_train, n_validation : int
        Transitions in each part.

    """

    train_loss: list = field(default_factory=list)
    validation_loss: list = field(default_factory=list)
    value_loss: list = field(default_factory=list)
    epochs: int = 0
    n_train: int = 0
    n_validation: int = 0

    def as_dict(self) -> dict:
        """JSON-friendly copy."""
        return {"train_loss": [float(x) for x in self.train_loss],
                "validation_loss": [float(x) for x in self.validation_loss],
                "value_loss": [float(x) for x in self.value_loss], "epochs": self.epochs,
                "n_train": self.n_train, "n_validation": self.n_validation}


def discounted_returns(rewards, episode_starts, gamma: float) -> np.ndarray:
    """Discounted return-to-go of each transition.

    rewards : (N,) array_like; episode_starts : (N,) bool, True at the first transition of an episode.
    Returns (N,) ndarray; each episode is summed to its own end (no bootstrap beyond it).
    """
    r = np.asarray(rewards, dtype=float)
    starts = np.asarray(episode_starts, dtype=bool)
    out = np.zeros_like(r)
    acc = 0.0
    for i in range(len(r) - 1, -1, -1):
        acc = r[i] + gamma * acc
        out[i] = acc
        if starts[i]:
            acc = 0.0
    return out


def _action_prediction(model, obs_t):
    """Deterministic action of the model's policy (torch, keeps the graph)."""
    policy = model.policy
    if hasattr(policy, "actor") and policy.actor is not None:          # SAC / TD3
        return policy.actor(obs_t, deterministic=True) if "deterministic" in _forward_args(policy.actor) \
            else policy.actor(obs_t)
    return policy.get_distribution(obs_t).distribution.mean           # PPO / A2C: Gaussian mean


def _forward_args(module) -> tuple:
    import inspect

    return tuple(inspect.signature(module.forward).parameters)


def _parameters(model):
    policy = model.policy
    if hasattr(policy, "actor") and policy.actor is not None:
        return list(policy.actor.parameters())
    return list(policy.parameters())


def behaviour_cloning(model, observations, actions, *, normalizer: ObsNormalizer | None = None,
                      returns=None, epochs: int = 30, batch_size: int = 256, learning_rate: float = 1e-3,
                      weight_decay: float = 0.0, validation_fraction: float = 0.1, value_coef: float = 0.5,
                      seed: int = 0, progress=None) -> BCResult:
    """Fit ``model``'s policy to expert ``actions`` by supervised learning (in place).

    Parameters
    ----------
    model : stable_baselines3 PPO, A2C, SAC or TD3
        The model whose policy is trained; its observation space must match ``observations``.
    observations : (N, D) array_like
        Raw (un-normalised) observations.
    actions : (N, A) array_like
        Expert actions in the action space (here [-1, 1]^3).
    normalizer : ObsNormalizer, optional
        Applied to ``observations`` before the policy sees them (default: no normalisation).
    returns : (N,) array_like, optional
        Discounted returns; with a PPO/A2C model the value head is regressed on them.
    epochs, batch_size, learning_rate, weight_decay : training settings (Adam).
    validation_fraction : float
        Share of transitions held back (chosen at random with ``seed``) for the validation loss.
    value_coef : float
        Weight of the value loss.
    seed : int
        Seeds the split, the shuffling and torch.
    progress : callable, optional
        Called as ``progress(epoch, train_loss, validation_loss)`` after each epoch.

    Returns
    -------
    BCResult

    """
    th = require("torch", "train")
    obs = np.asarray(observations, dtype=np.float64)
    act = np.asarray(actions, dtype=np.float64)
    if obs.ndim != 2 or act.ndim != 2 or obs.shape[0] != act.shape[0] or obs.shape[0] < 2:
        raise ValueError(f"observations (N, D) and actions (N, A) must share N >= 2, got {obs.shape}, {act.shape}")
    if obs.shape[1:] != tuple(model.observation_space.shape) or act.shape[1:] != tuple(model.action_space.shape):
        raise ValueError(f"demonstrations have observation size {obs.shape[1]} and action size {act.shape[1]}, "
                         f"the model {model.observation_space.shape} and {model.action_space.shape}")
    if not (0.0 <= validation_fraction < 1.0):
        raise ValueError(f"validation_fraction must be in [0, 1), got {validation_fraction}")
    normalizer = normalizer or ObsNormalizer.identity(obs.shape[1])
    policy = model.policy
    is_actor_critic = not (hasattr(policy, "actor") and policy.actor is not None)
    if is_actor_critic:
        target = np.clip(act, model.action_space.low, model.action_space.high)
    else:
        target = np.clip(policy.scale_action(act), -1.0 + 1e-4, 1.0 - 1e-4)   # tanh-squashed actor
    rng = np.random.default_rng(seed)
    th.manual_seed(seed)
    order = rng.permutation(obs.shape[0])
    n_val = int(round(validation_fraction * obs.shape[0]))
    val_idx, train_idx = order[:n_val], order[n_val:]
    device = policy.device
    X = th.as_tensor(normalizer.normalize(obs), device=device)
    Y = th.as_tensor(target, dtype=th.float32, device=device)
    R = None
    if returns is not None and is_actor_critic:
        R = th.as_tensor(np.asarray(returns, dtype=np.float32), device=device)
    opt = th.optim.Adam(_parameters(model), lr=learning_rate, weight_decay=weight_decay)
    result = BCResult(n_train=len(train_idx), n_validation=len(val_idx))
    policy.set_training_mode(True)
    for epoch in range(epochs):
        perm = train_idx[rng.permutation(len(train_idx))]
        tot, tot_v, n = 0.0, 0.0, 0
        for i in range(0, len(perm), batch_size):
            b = th.as_tensor(perm[i:i + batch_size], device=device)
            pred = _action_prediction(model, X[b])
            loss = th.mean((pred - Y[b]) ** 2)
            total = loss
            if R is not None:
                v = policy.predict_values(X[b]).flatten()
                v_loss = th.mean((v - R[b]) ** 2)
                total = loss + value_coef * v_loss
                tot_v += float(v_loss.detach()) * len(b)
            opt.zero_grad()
            total.backward()
            opt.step()
            tot += float(loss.detach()) * len(b)
            n += len(b)
        result.train_loss.append(tot / max(n, 1))
        if R is not None:
            result.value_loss.append(tot_v / max(n, 1))
        result.validation_loss.append(_mse(model, X, Y, val_idx, th) if n_val else math.nan)
        result.epochs = epoch + 1
        if progress is not None:
            progress(epoch, result.train_loss[-1], result.validation_loss[-1])
    policy.set_training_mode(False)
    return result


def _mse(model, X, Y, idx, th) -> float:
    model.policy.set_training_mode(False)
    with th.no_grad():
        b = th.as_tensor(idx, device=X.device)
        out = float(th.mean((_action_prediction(model, X[b]) - Y[b]) ** 2))
    model.policy.set_training_mode(True)
    return out
