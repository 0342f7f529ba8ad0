# Issue 27, item 1: DAgger with the re-planning expert (baselines/replanning_expert.py), continuing
# training/zoo/distil-accel-ensemble. Demonstrations of the issue-26 `optimal` (its plans are env actions) on
# 1000 training tasks (seeds 1-1000) in the acceleration mode and the "horizon" observation set; behaviour
# cloning continues the distilled network at a small learning rate (its weights and observation statistics,
# init_policy), then 3 DAgger rounds in which every 25th visited state (0.25 s) is re-planned with `optimal`
# and the steps until the next re-plan are labelled by tracking that fresh plan. best/ is chosen on all 100
# validation tasks after each round (round 0: after the cloning).
# pkm demos --expert optimal --task random --episodes 1000 --seed 1 --only-feasible --action-mode acceleration --observation horizon --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal26-accel-horizon-1000
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo bc --config training/configs/dagger_replan_distil.yaml --seed 0 --threads 2 --out runs/dagger-replan-distil
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/optimal26-accel-horizon-1000
  init_policy: training/zoo/distil-accel-ensemble
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  bc_epochs: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.05
  bc_value_coef: 0.0
  eval_episodes: 100             # best/ chosen on all 100 validation tasks, after each round
  dagger_iterations: 3
  dagger_epochs: 2
  dagger_expert: replan
  dagger_replan_every: 25        # steps (0.25 s) between re-plans from the visited state
  dagger_workers: 2
  dagger_tracking_time_s: 0.2
  dagger_noise_std: 0.03
  n_timesteps: 0
  gamma: 0.99
