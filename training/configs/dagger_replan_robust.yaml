# Tried on 2026-12-24, not shipped: 392 demonstrations kept of 400 (3 min), 2 DAgger rounds (21 min). On the 100
# validation tasks on sampled robots: 93 % / 0.665 after the cloning, 94 % / 0.682 after round 1 (best/), 86 % /
# 0.657 after round 2. best/ on the robust suite (200 test tasks x 5 robots at 10 %, python -m training.evaluate
# runs/dagger-replan-robust/best --suite robust --workers 2): 87.0 % / 0.635, against 87.8 % / 0.644 for the
# network it started from (training/zoo/distil-accel-ensemble), so nothing gained.
# Issue 29, item 3: a network trained for model error. DAgger with the re-planning expert (issue 27, item 1) in
# which the expert is `optimal` with an effort margin (rho_effort=0.89, the planner that keeps its success at
# +-10 % model error, docs/robustness.md), continuing training/zoo/distil-accel-ensemble; the DAgger rollouts and
# the validation run on sampled true robots (model_error=0.1), so best/ is chosen on them. Demonstrations of that
# planner on 400 training tasks in the acceleration mode and the "horizon" observation set, then 2 DAgger rounds
# in which every 25th visited state is re-planned with it. About 20 minutes on the 2-core machine.
# pkm demos --expert optimal --task random --episodes 400 --seed 1 --only-feasible --action-mode acceleration --observation horizon --option tracking_time_s=0.1 --option rho_effort=0.89 --workers 2 --out runs/data/optimal89-accel-horizon-400
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo bc --config training/configs/dagger_replan_robust.yaml --seed 0 --threads 2 --out runs/dagger-replan-robust
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/optimal89-accel-horizon-400
  init_policy: training/zoo/distil-accel-ensemble
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
    model_error: 0.1
  bc_epochs: 2
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-4
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.05
  bc_value_coef: 0.0
  eval_episodes: 100             # best/ chosen on all 100 validation tasks, after each round
  dagger_iterations: 2
  dagger_epochs: 2
  dagger_expert: replan
  dagger_replan_every: 25        # steps (0.25 s) between re-plans from the visited state
  dagger_workers: 2
  dagger_planner_options: {rho_effort: 0.89}
  dagger_tracking_time_s: 0.2
  dagger_noise_std: 0.03
  n_timesteps: 0
  gamma: 0.99
