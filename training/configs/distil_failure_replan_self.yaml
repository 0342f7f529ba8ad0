# Issue 27, item 1: the failure re-plans with the student as its own teacher. In distil_failure_replan2.yaml and
# distil_failure_replan_early.yaml every state but the re-planned ones is labelled by ensemble-accel-optimal-horizon,
# now 2 points below the student on the test set, and round 0 (its rollouts) lowers the student's validation.
# Here the teacher is `distil-accel-replan` itself: the labels off the failures hold the student where it is,
# and only the re-planned steps (4 re-plans 0.15 s apart before a termination, 10 copies) move it; the fresh
# training tasks of distil_failure_replan2.yaml (seeds 9701-19400); best/ chosen on the 1000 validation tasks.
# Run once (22 min): validation (1000 tasks) 95.6 % at the start, 95.8, 96.0, 96.1 % after rounds 0-2 (best/:
# round 2); test set 94.3 % against distil-accel-replan's 94.5 % (7 gained, 9 lost): a tie, not shipped.
# training/zoo/distil-accel-replan was retired when distil-accel-replan-effort replaced it (2026-12-25):
# git checkout bce062f -- training/zoo/distil-accel-replan restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan_self.yaml --seed 0 --threads 2 --out runs/distil-failure-replan-self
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
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 1000            # best/ chosen on the 1000 validation tasks (9000-9099, 30000-30899), after each round
  n_timesteps: 0
  gamma: 0.99
