# 2026-12-23 (docs/learning.md, "A longer horizon"): its best/ (0.5 M PPO steps) 98 % / 0.681 on the 100
# validation tasks, shipped as training/zoo/ppo-accel-optimal-horizon-3000 (held-out 93 % / 0.657).
# dagger_accel_optimal_horizon.yaml with 2.5x its demonstrations: its 1200 `optimal` tasks (seeds 1-1200) and
# 1800 more (seeds 1201-3000), each with one noisy copy, in the "horizon" observation set; fewer BC epochs and
# DAgger rounds (the data is 2.5x larger), and best/ chosen on all 100 validation tasks (issue 14: the step
# from 126 to 1200 demonstrations gave the largest gain).
# pkm demos --expert optimal --task random --episodes 1200 --seed 1 --only-feasible --action-mode acceleration --observation horizon --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-horizon-1200
# pkm demos --expert optimal --task random --episodes 1800 --seed 1201 --only-feasible --action-mode acceleration --observation horizon --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-horizon-1800b
# pkm train --algo bc --config training/configs/dagger_accel_optimal_horizon_3000.yaml --seed 0 --threads 2 --out runs/dagger-accel-optimal-horizon-3000
pkm_env/Redundant3PRRR-v0:
  dataset: [runs/data/optimal-accel-horizon-1200, runs/data/optimal-accel-horizon-1800b]
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  bc_normalize: identity    # the env's observations are O(1) already
  bc_ignore_obs: [26, 27, 28, 29, 30, 31]   # the last-step effort ratios: a feedback loop the clone misreads
  bc_epochs: 15
  bc_batch_size: 256
  bc_learning_rate: !!float 1e-3
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.1
  bc_value_coef: 0.5
  eval_episodes: 100             # best/ chosen on all 100 validation tasks
  dagger_iterations: 3
  dagger_epochs: 3
  dagger_tracking_time_s: 0.2    # [s] omega = 2 / tau of the tracking law
  dagger_beta: 0.0
  dagger_noise_std: 0.03         # DART: std of the noise on the executed actions (action units)
  # PPO fine-tuning of the DAgger result (ppo_accel_hard.yaml's updates: the clone has to move)
  n_timesteps: !!float 2e6
  n_envs: 64
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  eval_freq: 250000
  checkpoint_freq: 500000
