# Issue 27, item 1: a second pass of training/configs/distil_failure_replan_effort.yaml, from its network
# `distil-accel-replan-effort` (as its own teacher), on the training seeds 1-9700 (the validation seeds skipped;
# the first failure re-plan pass's tasks, new to this network's re-plans): the terminated episodes and those
# over an effort limit re-planned with `optimal` from 4 states 0.15 s apart; best/ on the 1000 validation tasks.
# Run once (53 min): 184 / 182 terminated and 245 / 247 over an effort limit of the 9600 student episodes in
# rounds 1-2, 1436 / 1435 re-plans, 932 / 925 without a certified plan; validation (1000 tasks) 96.0 % at the
# start, 95.9, 96.3, 96.2 % after rounds 0-2 (best/: round 1); test set (python -m training.evaluate
# runs/distil-failure-replan-effort2/best --suite test --workers 2) 95.7 % against distil-accel-replan-effort's
# 95.0 % (10 gained, 3 lost; 17 terminated against 24). Shipped at the next stop as
# training/zoo/distil-accel-replan-effort2 (python -m training.ship runs/distil-failure-replan-effort2/best --name
# distil-accel-replan-effort2), replacing its teacher: training/zoo/distil-accel-replan-effort was retired then
# (2026-12-25); git checkout 51c6d80 -- training/zoo/distil-accel-replan-effort restores it.
# Itself retired at the next stop (2026-12-25, stop 40), replaced by its third pass, distil_failure_replan_effort3.yaml:
# git checkout dedc34d -- training/zoo/distil-accel-replan-effort2 restores it (needed to re-run this config's
# successors, which start from it).
# pkm train --algo distil --config training/configs/distil_failure_replan_effort2.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-effort2
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-replan-effort
  init_policy: training/zoo/distil-accel-replan-effort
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
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
