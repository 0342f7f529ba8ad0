# Issue 27 (rigidity on the tasks both solve): the recipe of distil_failure_replan_effort3.yaml from its network
# `distil-accel-replan-effort3` (as its own teacher), with rigidity re-plans added: an episode that completes
# within the limits but whose least step rigidity is below 0.8 of the task's path-wise bound is re-planned once
# with `optimal`, 4 * 15 steps before its least rigid step, and relabelled from there (3 copies) where that plan
# is more rigid than the student was (baselines/distillation.py, rigidity_fraction). Seeds 1-9700 (the held-out
# seeds skipped; effort3 was trained on 9701-19400); best/ on the 1000 validation tasks.
# Run once (66 min, 2026-12-25, stop 41): validation (1000 tasks) 96.6 % at the start, 96.6, 95.4, 94.9 % after rounds
# 0-2, terminated 1.4, 1.4, 2.5, 2.8 %; mean min rigidity of the successes 0.663, 0.663, 0.670, 0.671 (+1.2 %).
# Rounds 1-2 re-planned 2278 / 2287 episodes for their rigidity and kept 1103 / 1111 of those plans (more rigid by
# 0.01 or more; 3500 / 3493 re-plans in all, 918 / 898 without a certified plan). More rigid where it succeeds, but
# twice the terminations: best/ stays the start's network, not shipped, not run on the test set.
# Its teacher, distil-accel-replan-effort3, was retired on 2026-12-25 (stop 42, replaced by its int16 copy):
# git checkout adfbabe -- training/zoo/distil-accel-replan-effort3 restores it before a re-run.
# pkm train --algo distil --config training/configs/distil_rigidity_replan.yaml --seed 0 --threads 2 --out runs/distil-rigidity-replan
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-replan-effort3
  init_policy: training/zoo/distil-accel-replan-effort3
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  distil_tasks: 9600
  distil_first_seed: 1
  distil_iterations: 3
  distil_epochs: 2
  distil_beta: 0.0
  distil_noise_std: 0.03
  distil_failure_replans: 4
  distil_failure_replan_every: 15
  distil_failure_weight: 10
  distil_failure_effort: true
  distil_rigidity_fraction: 0.8
  distil_rigidity_weight: 3
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
