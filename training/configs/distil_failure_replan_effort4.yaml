# Issue 27, item 1: a fourth pass of training/configs/distil_failure_replan_effort.yaml, from its third pass's
# network `distil-accel-replan-effort3` (as its own teacher), on the training seeds 1-9700 (those of the second
# pass, alternating with the third pass's 9701-19400, so this network's own failures there are new labels): the
# terminated episodes and those over an effort limit re-planned with `optimal` from 4 states 0.15 s apart; best/ on
# the 1000 validation tasks.
# Run once (44 min): validation (1000 tasks) 96.6 % at the start, 96.6, 96.4 and 96.3 % after rounds 0-2; rounds 1-2
# terminated 139 / 131 and completed over an effort limit 235 / 235 of the 9600 student episodes (1222 / 1206
# re-plans, 901 / 885 without a certified plan). best/ stayed the start's network: not run on the test set, not
# shipped (docs/history.md, stop 42).
# Its teacher, distil-accel-replan-effort3, was retired on 2026-12-25 (stop 42, replaced by its int16 copy):
# git checkout adfbabe -- training/zoo/distil-accel-replan-effort3 restores it before a re-run.
# pkm train --algo distil --config training/configs/distil_failure_replan_effort4.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-effort4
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
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
