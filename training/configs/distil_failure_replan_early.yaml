# Issue 27, item 1: the failure re-plans of training/configs/distil_failure_replan.yaml started farther back. A
# third of that recipe's re-plans (0.15-0.6 s before the terminating step) found no certified plan: the state
# was already lost. Here the 4 re-plans of a terminated student episode are 0.4 s apart (0.4-1.6 s before it),
# from `distil-accel-replan`, on the 9600 fresh training tasks of distil_failure_replan2.yaml (seeds
# 9701-19400), and best/ is chosen on the 1000 validation tasks.
# Run once (18 min): 465 / 453 re-plans, 100 / 99 without a certified plan (21 %, against 34 % from 0.15-0.6 s
# back); validation (1000 tasks) 95.6 % at the start, 95.0, 95.7, 95.8 % after rounds 0-2 (best/: round 2);
# test set 94.3 % against distil-accel-replan's 94.5 % (9 gained, 11 lost): a tie, not shipped (docs/history.md).
# training/zoo/distil-accel-replan was retired when distil-accel-replan-effort replaced it (2026-12-25):
# git checkout bce062f -- training/zoo/distil-accel-replan restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan_early.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-early
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/ensemble-accel-optimal-horizon
  init_policy: training/zoo/distil-accel-replan
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  distil_tasks: 9600
  distil_first_seed: 9701
  distil_iterations: 3
  distil_epochs: 2
  distil_beta: 0.0
  distil_noise_std: 0.03
  distil_failure_replans: 4
  distil_failure_replan_every: 40
  distil_failure_weight: 10
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
