# Issue 27, item 1: a third pass of training/configs/distil_failure_replan_effort.yaml, from its second pass's
# network `distil-accel-replan-effort2` (as its own teacher), on the training seeds from 9701 (9701-19400 with the
# held-out seeds 10000-10099 skipped; the seeds of the first effort pass, distil_failure_replan_effort.yaml,
# alternating with the second pass's 1-9700, so this network's own failures there are new labels): the terminated episodes and
# those over an effort limit re-planned with `optimal` from 4 states 0.15 s apart; best/ on the 1000 validation
# tasks.
# Run once (46 min): validation (1000 tasks) 96.3 % at the start, 96.2, **96.6** (round 1, best/), 96.6 % after rounds
# 0-2; rounds 1-2 terminated 149 / 150 and completed over an effort limit 231 / 240 of the 9600 student episodes
# (1212 / 1247 re-plans, 807 / 832 without a certified plan; distil_curve.json of the run). Test set (python -m training.evaluate
# runs/distil-failure-replan-effort3/best --suite test --workers 2) 96.1 % against distil-accel-replan-effort2's
# 95.7 % (7 gained, 3 lost; 15 terminated against 17). Shipped (2026-12-25, stop 40) as
# training/zoo/distil-accel-replan-effort3 (python -m training.ship runs/distil-failure-replan-effort3/best --name
# distil-accel-replan-effort3), replacing its teacher: training/zoo/distil-accel-replan-effort2 was retired then;
# git checkout dedc34d -- training/zoo/distil-accel-replan-effort2 restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan_effort3.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-effort3
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-replan-effort2
  init_policy: training/zoo/distil-accel-replan-effort2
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
