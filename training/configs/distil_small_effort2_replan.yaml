# Issue 27, the compute target with the success of the best network: the 128x128 student of
# distil_small_effort2.yaml (runs/distil-small-effort2/best, from
# pkm train --algo distil --config training/configs/distil_small_effort2.yaml --seed 0 --threads 1 --out runs/distil-small-effort2)
# continued by the recipe of distil_failure_replan_effort.yaml: the student as its own teacher, the terminated
# episodes and those over an effort limit re-planned with `optimal` from 4 states 0.15 s apart (10 copies), the
# fresh training tasks of seeds 9701-19400; best/ on the 1000 validation tasks.
# Run once (46 min): rounds 1-2 terminated 238 / 234 and completed over an effort limit 274 / 274 of the 9600
# student episodes, 1709 / 1698 re-plans, 938 / 929 without a certified plan; validation (1000 tasks) 95.6 % at
# the start, 95.8, 96.7 (round 1, best/), 96.3 % after rounds 0-2. Test set (python -m training.evaluate
# training/zoo/distil-accel-small-replan --suite test --workers 2): 95.1 % against distil-accel-replan-effort2's
# 95.7 % (11 gained, 17 lost) at half its compute per task. Shipped as training/zoo/distil-accel-small-replan
# (python -m training.ship runs/distil-small-effort2-replan/best --name distil-accel-small-replan) for the
# benchmarks in commit c8d7ff5 and retired in the next (the zoo holds at most 8 folders): git checkout c8d7ff5 --
# training/zoo/distil-accel-small-replan restores it; docs/history.md, stop 39.
# pkm train --algo distil --config training/configs/distil_small_effort2_replan.yaml --seed 0 --threads 2 --out runs/distil-small-effort2-replan
pkm_env/Redundant3PRRR-v0:
  distil_teacher: runs/distil-small-effort2/best
  init_policy: runs/distil-small-effort2/best
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5)"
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
