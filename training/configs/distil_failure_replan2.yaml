# Issue 27, item 1, a second pass of training/configs/distil_failure_replan.yaml: `distil-accel-replan` (that
# recipe's network) continued by the same recipe on 9600 fresh training tasks (seeds 9701-19400, the
# validation range skipped), so that the failures it re-plans are new ones: round 0 rolls out the teacher,
# rounds 1-2 the student alone; a terminated student episode is re-planned with `optimal` from 4 of its states,
# 0.15 s apart, and those steps enter 10 times (baselines/distillation.py, `failure_replans`).
# Run once (22 min): 218 and 210 of the 9600 student episodes terminated in rounds 1-2 (340 a round for the
# first pass on seeds 1-9600), 757 / 739 re-plans; validation (100 tasks, success + 0.5 x mean min rigidity)
# 100 % / 0.6893 at the start, 100 % / 0.6878, 99 % / 0.6904, 99 % / 0.6918 after rounds 0-2, so best/ is the
# start, distil-accel-replan itself. On the 1000-task validation suite (python -m training.evaluate POLICY --suite
# validation --n 1000 --workers 2) the start and the final round both solve 95.6 % (8 tasks gained, 8 lost):
# nothing shipped, and no round run on the test set (docs/history.md, stop 37).
# training/zoo/distil-accel-replan was retired when distil-accel-replan-effort replaced it (2026-12-25):
# git checkout bce062f -- training/zoo/distil-accel-replan restores it.
# pkm train --algo distil --config training/configs/distil_failure_replan2.yaml --seed 0 --threads 2 --out runs/distil-failure-replan2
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
