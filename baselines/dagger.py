"""DAgger with a tracking expert built from the demonstrations themselves, or with a re-planning expert.

Plain behaviour cloning drifts: a small action error moves zeta off the expert's path, into states the
demonstrations never show, and the clone fails there (covariate shift). DAgger (Ross et al. 2011) rolls the
clone out, asks the expert for the right action at the states it visits, aggregates, and refits.

Asking a planner about an arbitrary state means re-planning from it (``expert="replan"``, see
:mod:`baselines.replanning_expert`). The cheaper default expert is the
demonstration's own motion plus a critically damped tracking law, :class:`TrackingExpert`: at step ``k``
of a demonstrated task, with the state ``zeta_k`` and the previous command ``v0 = zetadot_k``,

``v1 = v0 + dt (a_ref_k + 2 omega (v_ref_k - v0) + omega^2 (zeta_ref_k - zeta_k))``, ``omega = 2 / tau``,

where the reference ``zeta_ref, v_ref`` (and ``a_ref`` from its differences) is read from the clean
demonstration's observations (the replayed plan, within 0.1 mm of it). On the reference the label is the
demonstrated command. The env is deterministic, so re-running a task reproduces its path.

In the env's ``action_mode="acceleration"`` the same law is the label's acceleration,
``a = a_ref_k + 2 omega (v_ref_k - v0) + omega^2 (zeta_ref_k - zeta_k)`` (a feedback ``u + K (x - x_ref)``
around the demonstration with the critically damped gain ``K = -[omega^2, 2 omega]`` per axis: free labels in
a tube around each demonstration), and the label is the action that executes it
(:class:`~baselines.acceleration_labels.AccelerationLabeler`, the inverse of the env's action map at the
visited state, clipped to the admissible interval where the correction asks for more than the limits
allow). The rollouts can add Gaussian noise to the executed actions (DART, ``noise_std``): in the
acceleration mode any action keeps the force, speed and stroke limits, so the noise explores states
around the learner's motion without leaving them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .acceleration_labels import AccelerationLabeler
from .actors import NumpyActor
from .behaviour_cloning import behaviour_cloning
from .normalization import ObsNormalizer
from .replanning_expert import episode_labels, replan_episodes, visited_state
from .sb3_policy import SavedPolicy
from .tracking_expert import TrackingExpert

__all__ = ["TrackingExpert", "DAggerResult", "tracking_experts", "dagger", "refit_round"]


def tracking_experts(transitions, *, dt: float, tau: float, zeta_max: float, v_max: float,
                     action_mode: str = "velocity") -> dict:
    """``{(task_id, seed): TrackingExpert}`` from the clean episodes of :class:`Transitions` (needs tasks).

    The reference's last state (not stored with the transitions) is extended from the last one by the
    last command: in ``"velocity"`` mode the commanded speed, in ``"acceleration"`` mode the speed held
    (the path ends at rest: the last step's acceleration is small).
    """
    if transitions.tasks is None:
        raise ValueError("the dataset's episodes carry no task options; DAgger needs (task_id, seed) per episode")
    out = {}
    starts = np.flatnonzero(transitions.episode_starts)
    ends = list(starts[1:]) + [len(transitions.episode_starts)]
    for e, (a, b) in enumerate(zip(starts, ends)):
        task = transitions.tasks[e]
        if task in out or not np.array_equal(transitions.actions[a:b], transitions.labels[a:b]):
            continue                                  # noisy copies: the clean episode is the reference
        obs = transitions.observations[a:b]
        # the last observation is not stored with the transitions: extend by the final command
        last = obs[-1].copy()
        v_last = transitions.actions[b - 1] if action_mode == "velocity" else obs[-1, 3:6]
        last[0:3] += dt * 0.5 * (obs[-1, 3:6] + v_last) * v_max / zeta_max
        last[3:6] = v_last
        out[task] = TrackingExpert.from_observations(np.vstack([obs, last]), dt=dt, tau=tau, zeta_max=zeta_max,
                                                     v_max=v_max)
    return out


@dataclass
class DAggerResult:
    """Per iteration: the share of rollouts that reached the end of the path, transitions added, BC losses.

    ``clip_share``: the share of the new labels' axes clipped to the admissible interval (acceleration
    mode; 0 in velocity mode); ``replanned_share``: the share of the new labels made by a fresh plan,
    ``replans`` / ``replans_failed``: re-plans asked and without a certified plan (``expert="replan"``);
    ``action_mode``, ``noise_std`` and ``expert`` the settings of the rounds.
    """

    completed: list = field(default_factory=list)
    added: list = field(default_factory=list)
    train_loss: list = field(default_factory=list)
    validation_loss: list = field(default_factory=list)
    clip_share: list = field(default_factory=list)
    replanned_share: list = field(default_factory=list)
    replans: list = field(default_factory=list)
    replans_failed: list = field(default_factory=list)
    action_mode: str = "velocity"
    noise_std: float = 0.0
    expert: str = "tracking"

    def as_dict(self) -> dict:
        """JSON-friendly copy."""
        return {"completed": self.completed, "added": self.added, "train_loss": self.train_loss,
                "validation_loss": self.validation_loss, "clip_share": self.clip_share,
                "replanned_share": self.replanned_share, "replans": self.replans,
                "replans_failed": self.replans_failed, "action_mode": self.action_mode,
                "noise_std": self.noise_std, "expert": self.expert}


def dagger(model, normalizer: ObsNormalizer, transitions, env, *, iterations: int = 3, tau: float = 0.1,
           epochs: int = 10, beta: float = 0.0, batch_size: int = 256, learning_rate: float = 1e-3,
           noise_std: float = 0.0, weight_decay: float = 0.0, seed: int = 0, progress=None,
           on_iteration=None, expert: str = "tracking", replan_every: int = 25, planner_options=None,
           workers: int = 1, ray_address: str | None = None, replan_progress: bool = False) -> DAggerResult:
    """Run ``iterations`` DAgger rounds on the demonstrated tasks, refitting ``model`` (in place).

    Parameters
    ----------
    model : SB3 model, already behaviour-cloned on ``transitions``.
    normalizer : ObsNormalizer of the policy.
    transitions : Transitions (with ``tasks``).
    env : gymnasium.Env, a ``pkm_env/Redundant3PRRR-v0`` (``episode_scores=None`` is fastest).
    iterations, epochs : DAgger rounds and BC epochs per round (on the aggregated data).
    tau : float
        [s] time constant of the tracking expert.
    beta : float
        Probability per step of executing the expert's action instead of the clone's (0: pure clone).
    batch_size, learning_rate, weight_decay, seed : BC settings.
    noise_std : float
        Std (action units) of Gaussian noise added to the executed actions of the rollouts (DART; >= 0);
        the labels are the expert's at the states reached.
    progress : callable, optional
        ``progress(iteration, completed_share, n_transitions)``.
    on_iteration : callable, optional
        ``on_iteration(iteration)`` after each round's refit (e.g. a validation evaluation).
    expert : {"tracking", "replan"}
        Who labels the visited states: the tracking law around the demonstration, or a fresh ``optimal``
        plan from the visited state every ``replan_every`` steps (>= 1) with the tracking law around it
        between re-plans (:mod:`baselines.replanning_expert`; ``planner_options``: keyword options of
        ``planners.plan``). The re-plans of a round are spread by :func:`baselines.parallel.fan_out` over
        ``workers`` processes or the Ray cluster ``ray_address``; ``replan_progress``: a progress bar of them.

    The env's ``action_mode`` decides the labels (see the module docstring); the demonstrations must
    have been recorded in the same mode.
    """
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
    if expert not in ("tracking", "replan"):
        raise ValueError(f"expert must be 'tracking' or 'replan', got {expert!r}")
    if not (isinstance(replan_every, (int, np.integer)) and replan_every >= 1):
        raise ValueError(f"replan_every must be an integer >= 1 (steps), got {replan_every!r}")
    base = env.unwrapped
    p = base.robot.params
    mode = getattr(base, "action_mode", "velocity")
    labeler = AccelerationLabeler(p, base.dt, base.force_margin) if mode == "acceleration" else None
    experts = tracking_experts(transitions, dt=base.dt, tau=tau, zeta_max=p.zeta_max, v_max=p.zeta_speed_limit,
                               action_mode=mode)
    obs_all, lab_all = [transitions.observations], [transitions.labels]
    rng = np.random.default_rng(seed)
    policy = SavedPolicy(model, normalizer, {"name": "dagger"}, ".")
    result = DAggerResult(action_mode=mode, noise_std=float(noise_std), expert=expert)
    low, high = env.action_space.low, env.action_space.high
    for it in range(iterations):
        policy.fast = None
        policy.fast = NumpyActor.build(model)
        episodes, done = [], 0
        for (task_id, task_seed), demo in experts.items():
            options = {"task": task_id} | ({"task_seed": task_seed} if task_seed is not None else {})
            obs, _ = env.reset(seed=0, options=options)
            ep_obs, visited = [], []
            for k in range(len(demo)):
                ep_obs.append(obs)
                if expert == "replan" and k % replan_every == 0:
                    visited.append(visited_state(env))
                if beta > 0 and rng.random() < beta:           # the expert's action: its label, now
                    act = (demo.label(k, obs) if labeler is None else
                           demo.acceleration_label(labeler, base.task, k, obs).action.astype(np.float32))
                else:
                    act = policy.predict(obs)[0]
                if noise_std > 0:
                    act = np.clip(act + rng.normal(0.0, noise_std, size=act.shape), low, high).astype(np.float32)
                obs, _, terminated, truncated, _ = env.step(act)
                if terminated:
                    break
                if truncated:
                    done += 1
                    break
            episodes.append((task_id, task_seed, demo, base.task, np.asarray(ep_obs), visited))
        plans = [[None] for _ in episodes]
        if expert == "replan":
            plans = replan_episodes([(tid, ts, vis) for tid, ts, _, _, _, vis in episodes], p, base.dt,
                                    planner_options=planner_options, workers=workers, ray_address=ray_address,
                                    progress=replan_progress, desc=f"re-plans, round {it + 1}")
        new_obs, new_lab, clipped, replanned, asked, failed = [], [], 0, 0, 0, 0
        for (_, _, demo, task, ep_obs, visited), ep_plans in zip(episodes, plans):
            starts = [v[0] for v in visited] if expert == "replan" else [0]
            lab, c, r = episode_labels(demo, starts, ep_plans, ep_obs, labeler=labeler, task=task)
            new_obs.append(ep_obs.astype(np.float32))
            new_lab.append(lab)
            clipped, replanned = clipped + c, replanned + r
            asked += len(visited)
            failed += sum(x is None for x in ep_plans) if expert == "replan" else 0
        new_obs, new_lab = np.concatenate(new_obs), np.concatenate(new_lab)
        obs_all.append(new_obs)
        lab_all.append(new_lab)
        result.completed.append(done / max(len(experts), 1))
        result.added.append(len(new_obs))
        result.clip_share.append(clipped / max(3 * len(new_obs), 1))
        result.replanned_share.append(replanned / max(len(new_obs), 1))
        result.replans.append(asked)
        result.replans_failed.append(failed)
        refit_round(model, normalizer, obs_all, lab_all, result, it, epochs=epochs, batch_size=batch_size,
                    learning_rate=learning_rate, weight_decay=weight_decay, seed=seed, progress=progress,
                    on_iteration=on_iteration)
    return result


def refit_round(model, normalizer: ObsNormalizer, obs_all: list, lab_all: list, result, it: int, *, epochs: int,
                batch_size: int, learning_rate: float, weight_decay: float, seed: int, progress=None,
                on_iteration=None) -> None:
    """The end of an aggregating round ``it`` (DAgger, :mod:`baselines.distillation`): refit and report.

    Behaviour-clones ``model`` on all rounds' observations ``obs_all`` and labels ``lab_all`` (lists of
    (N_r, D) and (N_r, A) arrays) with BC seed ``seed + it + 1``, appends the final losses to
    ``result.train_loss`` and ``result.validation_loss``, then calls ``progress(it, result.completed[-1],
    n_transitions)`` and ``on_iteration(it)`` where given.
    """
    res = behaviour_cloning(model, np.concatenate(obs_all), np.concatenate(lab_all), normalizer=normalizer,
                            epochs=epochs, batch_size=batch_size, learning_rate=learning_rate,
                            weight_decay=weight_decay, seed=seed + it + 1)
    result.train_loss.append(res.train_loss[-1])
    result.validation_loss.append(res.validation_loss[-1])
    if progress is not None:
        progress(it, result.completed[-1], sum(len(o) for o in obs_all))
    if on_iteration is not None:
        on_iteration(it)
