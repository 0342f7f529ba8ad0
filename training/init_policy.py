"""Starting a training run from a saved policy: the teacher of ``distil`` and the ``init_policy`` of PPO.

:func:`load_teacher` and :func:`load_init_policy` load a saved policy folder and check that its env settings
(:data:`SPACE_KEYS`: what the observations and actions mean) are the config's; :func:`load_init_policy` also
widens a network whose observation set the config extends (``"lookahead"`` -> ``"horizon"``) so that it acts
exactly as the saved one (:func:`widened_state`, :func:`widened_normalizer`).
"""

from __future__ import annotations

import numpy as np

from baselines.normalization import ObsNormalizer
from baselines.policies import load_policy
from pkm_env.envs.observations import DEFAULT_OBSERVATION, EXTENDS
from pkm_env.errors import InvalidInputError

__all__ = ["SPACE_KEYS", "load_teacher", "require_same_spaces", "load_init_policy", "widened_state",
           "widened_normalizer"]

#: the env kwargs a saved policy must share with the config (what the observations and actions mean)
SPACE_KEYS = ("action_mode", "observation", "dt", "robot_params")


def load_teacher(folder, env_kwargs: dict):
    """The saved teacher policy of ``algo="distil"`` (any policy folder, an ensemble too), checked for the config."""
    if not folder:
        raise InvalidInputError("algo 'distil' needs the config key 'distil_teacher' (a saved policy folder)")
    teacher = load_policy(folder)
    require_same_spaces("distil_teacher", folder, teacher.meta.get("env_kwargs") or {}, env_kwargs)
    return teacher


def require_same_spaces(role: str, folder, theirs: dict, ours: dict, *, skip=(), hints=None) -> None:
    """:class:`InvalidInputError` unless the saved policy's :data:`SPACE_KEYS` env kwargs equal the config's.

    What the observations and actions mean must agree; the reward settings may differ. ``skip``: keys not
    compared; ``hints``: ``{key: text}`` appended to that key's message.
    """
    for key in SPACE_KEYS:
        if key not in skip and theirs.get(key) != ours.get(key):
            raise InvalidInputError(f"{role}: {str(folder)!r} was trained with {key}={theirs.get(key)!r}, "
                                    f"the config's env_kwargs have {key}={ours.get(key)!r}; these must agree"
                                    + (hints or {}).get(key, ""))


def load_init_policy(model, folder, env_kwargs: dict, venv=None, seed: int = 0) -> ObsNormalizer:
    """Copy the weights of the saved PPO policy ``folder`` into ``model``; returns its observation normaliser.

    The folder must be a PPO policy folder trained with the same :data:`SPACE_KEYS` env settings (the
    reward settings may differ) and the same network (``policy_kwargs``); otherwise a clear error. One
    exception: a config whose ``observation`` set extends the saved one (``"horizon"`` after
    ``"lookahead"``, :data:`pkm_env.envs.observations.EXTENDS`) widens the network: the first layers'
    weights of the appended entries start at 0, so the widened policy acts exactly as the saved one, and
    their normalisation statistics are measured on ``venv`` (the unnormalised training envs) driven by it.
    """
    saved = load_policy(folder)
    if getattr(saved, "model", None) is None or type(saved.model).__name__ != "PPO":
        raise InvalidInputError(f"init_policy: {str(folder)!r} is not a saved PPO policy folder")
    theirs, ours = saved.meta.get("env_kwargs") or {}, env_kwargs
    theirs_obs = theirs.get("observation") or DEFAULT_OBSERVATION
    ours_obs = ours.get("observation") or DEFAULT_OBSERVATION
    widen = theirs_obs != ours_obs and EXTENDS.get(ours_obs) == theirs_obs
    require_same_spaces("init_policy", folder, theirs, ours, skip=("observation",) if widen else (),
                         hints={"observation": " (or the config's observation set must extend the saved one)"})
    state = saved.model.policy.state_dict()
    if widen:
        state = widened_state(state, model.policy.state_dict())
    try:
        model.policy.load_state_dict(state)
    except RuntimeError as exc:
        raise InvalidInputError(f"init_policy: the network of {str(folder)!r} differs from the config's "
                                f"policy_kwargs: {exc}") from exc
    if not widen:
        return saved.normalizer
    return widened_normalizer(model, saved.normalizer, venv, seed)


def widened_state(saved: dict, target: dict) -> dict:
    """``saved`` with each first-layer weight (out, d_old) padded by zero columns to ``target``'s (out, d_new)."""
    out = {}
    for key, w in saved.items():
        t = target.get(key)
        if t is not None and w.shape != t.shape:     # (a missing key: load_state_dict names it)
            if w.ndim != 2 or w.shape[0] != t.shape[0] or w.shape[1] > t.shape[1]:
                raise InvalidInputError(f"init_policy: cannot widen {key} of shape {tuple(w.shape)} to "
                                        f"{tuple(t.shape)}")
            pad = t.new_zeros(t.shape)
            pad[:, :w.shape[1]] = w
            w = pad
        out[key] = w
    return out


def widened_normalizer(model, normalizer: ObsNormalizer, venv, seed: int, steps: int = 300) -> ObsNormalizer:
    """``normalizer`` with the statistics of the appended entries measured on ``venv`` driven by ``model``."""
    d_old, d_new = normalizer.dim, int(model.observation_space.shape[0])
    wide = ObsNormalizer(np.concatenate([normalizer.mean, np.zeros(d_new - d_old)]),
                         np.concatenate([normalizer.var, np.ones(d_new - d_old)]), normalizer.clip,
                         normalizer.epsilon)
    venv.seed(seed)
    obs = venv.reset()
    seen = [obs]
    for _ in range(steps):                      # the new entries have 0 weights: the saved policy acts
        action, _ = model.predict(wide.normalize(obs), deterministic=True)
        obs, *_ = venv.step(action)
        seen.append(obs)
    fit = ObsNormalizer.fit(np.concatenate(seen)[:, d_old:], clip=normalizer.clip)
    return ObsNormalizer(np.concatenate([normalizer.mean, fit.mean]), np.concatenate([normalizer.var, fit.var]),
                         normalizer.clip, normalizer.epsilon)
