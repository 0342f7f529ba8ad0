# Issue 27, item 1 with the distillation: `distil-accel-ensemble` continued on 9600 training tasks (seeds 1-9600:
# its 4800 and as many new ones) with its teacher's labels everywhere except where the student fails: a
# student episode the env terminates (mostly a pose out of reach) is re-planned with `optimal` from 4 of its
# states, 0.15 s apart, the last 0.15 s before the terminating step, and the steps from each re-plan on are
# labelled by tracking the fresh plan (baselines/distillation.py, `failure_replans`), 10 copies of them in the
# aggregate. Round 0 rolls out the teacher (its states, its labels), rounds 1-2 the student alone (beta 0).
# Shipped as training/zoo/distil-accel-replan (in commit d2d1ce5, retired in the next, back in the zoo in place
# of distil-accel-ensemble at stop 37, retired again when distil-accel-replan-effort replaced it).
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# training/zoo/distil-accel-replan was retired when distil-accel-replan-effort replaced it (2026-12-25):
# git checkout bce062f -- training/zoo/distil-accel-replan restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan.yaml --seed 0 --threads 2 --out runs/distil-failure-replan
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/ensemble-accel-optimal-horizon
  init_policy: training/zoo/distil-accel-ensemble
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
  dagger_tracking_time_s: 0.2
  dagger_workers: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  eval_episodes: 100             # best/ chosen on all 100 validation tasks, after each round
  n_timesteps: 0
  gamma: 0.99
