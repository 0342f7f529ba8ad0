# Issue 27: distil_rigidity_replan.yaml made gentler, to tell whether its lost successes come from the volume of
# the rigidity labels or from the labels themselves: rigidity re-plans below 0.7 (not 0.8) of the path-wise bound,
# one copy (not 3) of the relabelled steps, and two rounds (the start's round 0 and one round of re-plans).
# Run once (33 min, 2026-12-25, stop 41): round 1 re-planned 1652 of the 9600 episodes for their rigidity and kept 802
# plans (2874 re-plans in all, 918 without a certified plan). Validation (1000 tasks) 96.6 % at the start, 96.6,
# 96.3 %; terminated 1.4, 1.4, 1.7 %; mean min rigidity of the successes 0.663, 0.663, 0.664 (+0.2 %). Less of both
# effects; best/ stays the start's network, not shipped, not run on the test set.
# Its teacher, distil-accel-replan-effort3, was retired on 2026-12-25 (stop 42, replaced by its int16 copy):
# git checkout adfbabe -- training/zoo/distil-accel-replan-effort3 restores it before a re-run.
# pkm train --algo distil --config training/configs/distil_rigidity_replan_gentle.yaml --seed 0 --threads 2 --out runs/distil-rigidity-replan-gentle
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
  distil_iterations: 2
  distil_epochs: 2
  distil_beta: 0.0
  distil_noise_std: 0.03
  distil_failure_replans: 4
  distil_failure_replan_every: 15
  distil_failure_weight: 10
  distil_failure_effort: true
  distil_rigidity_fraction: 0.7
  distil_rigidity_weight: 1
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
