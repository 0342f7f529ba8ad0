"""Policy distillation by DAgger: one network learns to act as a teacher policy (e.g. an ensemble) acts.

An ensemble of K networks costs about K forward passes per step. Distillation (Rusu et al. 2016, "Policy
distillation") fits one network to the teacher's actions; done on the states the *student* visits, it is
DAgger (Ross et al. 2011) with the teacher as the expert, so the student also learns the teacher's
corrections where its own errors take it, not only the teacher's own motion.

Round ``i`` (0, 1, ...) rolls out, on every training task, the student with probability ``1 - beta_i`` per
step and the teacher otherwise (``beta_0 = 1``: the teacher's own rollouts; ``beta_i = beta ** i``),
with Gaussian noise of std ``noise_std`` on the executed actions (DART; in the env's acceleration mode
every action keeps the limits, so the noise only widens the states seen). Every visited state is labelled
with the teacher's deterministic action (one batched call per episode), the labels of all rounds are
aggregated, and the student is refitted on them as in DAgger (:func:`~baselines.dagger.refit_round`).
The teacher is any policy object with SB3's ``predict(obs) -> (action, state)`` on raw observations.

Re-planned labels where the student fails (``failure_replans`` > 0; issue 27, item 1): in rounds ``i >= 1``
an episode that the env terminated (a pose out of reach, the stroke left) is re-planned with ``optimal``
(:mod:`baselines.replanning_expert`) from ``failure_replans`` of its visited states, every
``failure_replan_every`` steps before the terminating step; the steps from each re-plan on are labelled by
tracking that fresh plan instead of by the teacher (the teacher keeps the steps where no certified plan
exists), and those steps enter the aggregate ``failure_weight`` times. With ``failure_effort`` an episode that
reaches the end of the path but exceeds an effort limit on the way (a step's peak effort ratio above
:data:`~pkm_env.limits.LIMIT_FACTOR`) is re-planned the same way, before its first such step. The teacher's
labels are the student's target everywhere else, so the re-plans only correct it where it fails. The re-plans of a round
are spread by :func:`~baselines.replanning_expert.replan_episodes` (``fan_out``).

Re-planned labels where the student is not rigid (``rigidity_fraction`` > 0, with ``failure_replans`` > 0): an
episode of a round ``i >= 1`` that is not re-planned above (it reached the end within the limits watched) but whose
least step rigidity is below ``rigidity_fraction`` times the task's path-wise bound (``task.branch_bound``) is
re-planned once, ``failure_replans * failure_replan_every`` steps before its least rigid step (or from its
start). The fresh plan labels the steps from there on only if it is more rigid than the student was over them
(its least rigidity at the step ends at least :data:`RIGIDITY_GAIN` above the student's least step rigidity
there); those steps enter the aggregate ``rigidity_weight`` times.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pkm_env.kinematics import rigidity
from pkm_env.limits import LIMIT_FACTOR

from .acceleration_labels import AccelerationLabeler
from .actors import NumpyActor
from .dagger import refit_round
from .normalization import ObsNormalizer
from .replanning_expert import episode_labels, replan_episodes, visited_state
from .sb3_policy import SavedPolicy

__all__ = ["DistillationResult", "distil", "RIGIDITY_GAIN"]

#: the least gain in min rigidity kappa_inv (over the steps it labels) for a rigidity re-plan to relabel them
RIGIDITY_GAIN = 0.01


@dataclass
class DistillationResult:
    """Per round: what the rollouts executed, what they added, and how far the student is from its teacher.

    ``beta``: the probability of a teacher step; ``completed``: the share of rollouts that reached the end
    of the path; ``added``: transitions; ``train_loss``, ``validation_loss``: the refit's mean squared action
    errors (actions in [-1, 1]); ``gap_before``: the mean squared gap between the student's and the teacher's
    actions on the round's new states before the refit (how far the student acted from its teacher where it
    went). With failure re-plans: ``failed``, the episodes the env terminated; ``effort_failed``, the completed
    ones over an effort limit that were re-planned (``failure_effort``); ``replans``, ``replans_failed``: the
    re-plans asked and those without a certified plan; ``replanned``: the steps labelled by a fresh plan.
    With rigidity re-plans: ``rigidity_low``, the episodes re-planned for their rigidity, and
    ``rigidity_kept``, those whose fresh plan was more rigid and relabelled them (their steps are in
    ``replanned``, their re-plans in ``replans`` and ``replans_failed``).
    """

    beta: list = field(default_factory=list)
    completed: list = field(default_factory=list)
    added: list = field(default_factory=list)
    gap_before: list = field(default_factory=list)
    train_loss: list = field(default_factory=list)
    validation_loss: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    replans: list = field(default_factory=list)
    effort_failed: list = field(default_factory=list)
    replans_failed: list = field(default_factory=list)
    replanned: list = field(default_factory=list)
    rigidity_low: list = field(default_factory=list)
    rigidity_kept: list = field(default_factory=list)
    noise_std: float = 0.0

    def as_dict(self) -> dict:
        """JSON-friendly copy."""
        return {"beta": self.beta, "completed": self.completed, "added": self.added, "gap_before": self.gap_before,
                "train_loss": self.train_loss, "validation_loss": self.validation_loss, "failed": self.failed,
                "effort_failed": self.effort_failed, "replans": self.replans, "replans_failed": self.replans_failed,
                "replanned": self.replanned, "rigidity_low": self.rigidity_low, "rigidity_kept": self.rigidity_kept,
                "noise_std": self.noise_std}


def _check(name: str, value, low: float, high: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be a finite number in [{low}, {high}], got {value!r}")
    return value


def distil(model, normalizer: ObsNormalizer, teacher, env, tasks, *, iterations: int = 3, epochs: int = 3,
           beta: float = 0.5, noise_std: float = 0.0, batch_size: int = 1024, learning_rate: float = 3e-4,
           weight_decay: float = 0.0, seed: int = 0, progress=None, on_iteration=None, failure_replans: int = 0,
           failure_replan_every: int = 10, failure_weight: int = 1, tracking_time_s: float = 0.1,
           planner_options=None, workers: int = 1, ray_address: str | None = None,
           replan_progress: bool = False, failure_effort: bool = False, rigidity_fraction: float = 0.0,
           rigidity_weight: int = 1) -> DistillationResult:
    """Run ``iterations`` distillation rounds (see the module docstring), refitting ``model`` in place.

    Parameters
    ----------
    model : SB3 model (PPO/A2C or SAC/TD3), the student, e.g. a copy of one of the teacher's members.
    normalizer : ObsNormalizer of the student (raw observations -> its inputs).
    teacher : policy object, ``teacher.predict(obs (n, D)) -> ((n, A) actions, _)`` deterministic.
    env : gymnasium.Env, a ``pkm_env/Redundant3PRRR-v0`` in the teacher's settings (``episode_scores=None``
        is fastest); its observation and action spaces are the student's.
    tasks : sequence of ``(task_id, task_seed)`` (``task_seed`` None for a fixed task): the training tasks,
        disjoint from the validation and held-out seeds.
    iterations : int >= 1; epochs : int >= 1, BC epochs per round on the aggregated data.
    beta : float in [0, 1]; round ``i >= 1`` executes the teacher's action with probability ``beta ** i``.
    noise_std : float in [0, 1], std (action units) of the noise on the executed actions.
    batch_size, learning_rate, weight_decay, seed : BC settings; ``seed`` also draws the mixing and noise.
    progress : callable, optional, ``progress(round, completed_share, n_transitions)``.
    on_iteration : callable, optional, ``on_iteration(round)`` after each refit (e.g. a validation run).
    failure_replans, failure_replan_every, failure_weight : int
        Re-plans per terminated episode of rounds >= 1 (0: none), the steps between them (the last one
        that many steps before the terminating step) and the copies of the re-planned steps in the
        aggregate (see the module docstring).
    failure_effort : bool
        Also re-plan (``failure_replans`` > 0) the completed episodes that exceed an effort limit, from
        before their first step over it.
    tracking_time_s : float
        [s] time constant of the tracking law around a fresh plan (> the env's dt).
    planner_options, workers, ray_address, replan_progress :
        ``optimal``'s keyword options, and :func:`~baselines.parallel.fan_out`'s processes, Ray cluster and
        progress bar for the re-plans.
    """
    if int(iterations) < 1 or int(epochs) < 1:
        raise ValueError(f"iterations and epochs must be >= 1, got {iterations!r} and {epochs!r}")
    beta = _check("beta", beta, 0.0, 1.0)
    noise_std = _check("noise_std", noise_std, 0.0, 1.0)
    rigidity_fraction = _check("rigidity_fraction", rigidity_fraction, 0.0, 1.0)
    for name, value, least in (("failure_replans", failure_replans, 0), ("failure_weight", failure_weight, 1),
                               ("failure_replan_every", failure_replan_every, 1),
                               ("rigidity_weight", rigidity_weight, 1)):
        if not (isinstance(value, (int, np.integer)) and value >= least):
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    if not isinstance(failure_effort, (bool, np.bool_)):
        raise ValueError(f"failure_effort must be True or False, got {failure_effort!r}")
    tasks = list(tasks)
    if not tasks:
        raise ValueError("tasks is empty: distillation needs training tasks [(task_id, task_seed), ...]")
    rng = np.random.default_rng(seed)
    student = SavedPolicy(model, normalizer, {"name": "student"}, ".")
    low, high = env.action_space.low, env.action_space.high
    base = env.unwrapped
    p = base.robot.params
    labeler = tracking = None
    if failure_replans:
        labeler = AccelerationLabeler(p, base.dt, base.force_margin) if base.action_mode == "acceleration" else None
        tracking = dict(dt=base.dt, tau=float(tracking_time_s), zeta_max=p.zeta_max, v_max=p.zeta_speed_limit)
    obs_all, lab_all = [], []
    result = DistillationResult(noise_std=noise_std)
    for it in range(int(iterations)):
        student.fast = NumpyActor.build(model)          # the refitted weights
        p_teacher = 1.0 if it == 0 else beta ** it
        new_obs, new_lab, done = [], [], 0
        gap, n_gap = 0.0, 0
        failures, n_terminated, n_effort = [], 0, 0     # (index in new_obs, task, its visited re-plan states)
        replan = failure_replans > 0 and it > 0
        watch_effort = replan and failure_effort        # look for the first step over an effort limit
        watch_rigidity = replan and rigidity_fraction > 0.0
        not_rigid = []                                  # rigidity re-plans: (index, task, its state, step rigidities)
        for task_id, task_seed in tasks:
            options = {"task": task_id} | ({"task_seed": int(task_seed)} if task_seed is not None else {})
            obs, _ = env.reset(seed=0, options=options)
            ep_obs, visited, first_over, step_rig = [], [], None, []
            while True:
                ep_obs.append(obs)
                if replan:
                    visited.append(visited_state(env))
                if p_teacher >= 1.0 or (p_teacher > 0.0 and rng.random() < p_teacher):
                    act = teacher.predict(obs)[0]
                else:
                    act = student.predict(obs)[0]
                if noise_std > 0:
                    act = np.clip(act + rng.normal(0.0, noise_std, size=act.shape), low, high).astype(np.float32)
                obs, _, terminated, truncated, info = env.step(act)
                if watch_effort and first_over is None and info["peak_effort_ratio"] > LIMIT_FACTOR:
                    first_over = len(ep_obs) - 1
                if watch_rigidity:
                    step_rig.append(float(info["min_rigidity"]))
                if terminated or truncated:
                    done += int(truncated and not terminated)
                    break
            ep_obs = np.asarray(ep_obs, np.float32)
            labels = np.asarray(teacher.predict(ep_obs)[0], np.float32)      # one batched call per episode
            gap += float(np.sum((np.asarray(student.predict(ep_obs)[0], np.float32) - labels) ** 2))
            n_gap += labels.size
            kf = None
            if replan and terminated:
                n_terminated += 1
                kf = len(ep_obs) - 1
            elif replan and first_over is not None:
                n_effort += 1
                kf = first_over
            if kf is not None:
                ks = [kf - j * failure_replan_every for j in range(failure_replans, 0, -1)
                      if kf - j * failure_replan_every >= 0]
                if ks:
                    failures.append((len(new_obs), task_id, task_seed, base.task, [visited[k] for k in ks]))
            elif watch_rigidity and step_rig and min(step_rig) < rigidity_fraction * float(base.task.branch_bound):
                k0 = max(int(np.argmin(step_rig)) - failure_replans * failure_replan_every, 0)
                not_rigid.append((len(new_obs), task_id, task_seed, base.task, visited[k0], np.asarray(step_rig)))
            new_obs.append(ep_obs)
            new_lab.append(labels)
        asked = lost = replanned = kept = 0
        if failures or not_rigid:
            plans = replan_episodes([(tid, ts, vis) for _, tid, ts, _, vis in failures]
                                    + [(tid, ts, [v]) for _, tid, ts, _, v, _ in not_rigid], p, base.dt,
                                    planner_options=planner_options, workers=workers, ray_address=ray_address,
                                    progress=replan_progress,
                                    desc=f"re-plans where the student failed or was not rigid, round {it}")
            plans, rigidity_plans = plans[:len(failures)], plans[len(failures):]
            for (j, _, _, task, v, step_rig), (plan,) in zip(not_rigid, rigidity_plans):
                asked, lost = asked + 1, lost + (plan is None)
                k0 = int(v[0])
                if plan is None or not _more_rigid(p, task, base.dt, k0, plan[0], step_rig[k0:]):
                    continue
                lab, _, r = episode_labels(None, [k0], [plan], new_obs[j], labeler=labeler, task=task,
                                           fallback=new_lab[j], tracking=tracking)
                new_lab[j], replanned, kept = lab, replanned + r, kept + 1
                new_obs += [new_obs[j][k0:]] * (rigidity_weight - 1)
                new_lab += [lab[k0:]] * (rigidity_weight - 1)
            for (j, _, _, task, vis), ep_plans in zip(failures, plans):
                starts = [v[0] for v in vis]
                lab, _, r = episode_labels(None, starts, ep_plans, new_obs[j], labeler=labeler, task=task,
                                           fallback=new_lab[j], tracking=tracking)
                new_lab[j] = lab
                asked, lost, replanned = asked + len(vis), lost + sum(x is None for x in ep_plans), replanned + r
                first = next((k for k, pl in zip(starts, ep_plans) if pl is not None), None)
                if first is not None:                     # the re-planned steps, weighted by repetition
                    new_obs += [new_obs[j][first:]] * (failure_weight - 1)
                    new_lab += [lab[first:]] * (failure_weight - 1)
        obs_all.append(np.concatenate(new_obs))
        lab_all.append(np.concatenate(new_lab))
        result.beta.append(p_teacher)
        result.completed.append(done / len(tasks))
        result.added.append(int(len(obs_all[-1])))
        result.gap_before.append(gap / n_gap)
        result.failed.append(n_terminated)
        result.effort_failed.append(n_effort)
        result.replans.append(asked)
        result.replans_failed.append(lost)
        result.replanned.append(replanned)
        result.rigidity_low.append(len(not_rigid))
        result.rigidity_kept.append(kept)
        refit_round(model, normalizer, obs_all, lab_all, result, it, epochs=int(epochs), batch_size=batch_size,
                    learning_rate=learning_rate, weight_decay=weight_decay, seed=seed, progress=progress,
                    on_iteration=on_iteration)
    return result


def _more_rigid(params, task, dt: float, k0: int, zeta_plan, student_rigidity) -> bool:
    """Whether a plan from step ``k0`` is more rigid than the student was from there.

    ``zeta_plan`` (S+1, 3) [m]: the plan's zeta at the step ends from step ``k0`` on; ``student_rigidity``
    (n,): the student's least kappa_inv over each of its steps from ``k0`` on. True when the plan's least
    kappa_inv at its step ends (on the task's poses there) is at least :data:`RIGIDITY_GAIN` above the
    student's least.
    """
    t = (k0 + np.arange(len(zeta_plan))) * float(dt)
    plan_rigidity = rigidity(params, task.pose(t)[0], np.asarray(zeta_plan, float))
    return bool(np.min(plan_rigidity) >= np.min(student_rigidity) + RIGIDITY_GAIN)
