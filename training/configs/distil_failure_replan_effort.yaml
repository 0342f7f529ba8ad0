# Issue 27, item 1: the failure re-plans of distil_failure_replan_self.yaml (the student as its own teacher) on
# both kinds of failure. Of distil-accel-replan's 55 test-set failures 26 complete the path over an effort limit
# (22 of them at a min rigidity below 0.01), and only the 29 terminations were re-planned; here the completed
# episodes over an effort limit are re-planned too, from before their first step over it
# (distil_failure_effort). The fresh training tasks of distil_failure_replan2.yaml (seeds 9701-19400); best/
# chosen on the 1000 validation tasks.
# Run once (44 min): 216 / 210 terminated and 303 / 309 completed over an effort limit of the 9600 student
# episodes in rounds 1-2, 1719 / 1713 re-plans, 929 / 921 of them without a certified plan; validation (1000
# tasks) 95.6 % at the start, 95.8, 96.0, 96.0 % after rounds 0-2 (best/: round 1); test set 95.0 % against
# distil-accel-replan's 94.5 % (11 gained, 6 lost). Shipped as training/zoo/distil-accel-replan-effort
# (python -m training.ship runs/distil-failure-replan-effort/best --name distil-accel-replan-effort), retired when
# distil-accel-replan-effort2 replaced it (2026-12-25): git checkout 51c6d80 -- training/zoo/distil-accel-replan-effort
# restores it.
# training/zoo/distil-accel-replan was retired when distil-accel-replan-effort replaced it (2026-12-25):
# git checkout bce062f -- training/zoo/distil-accel-replan restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan_effort.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-effort
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-replan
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
