# 2026-12-23 (docs/learning.md, "A longer horizon"): its best/ is the DAgger result (no PPO step beat it on
# validation: 98 % / 0.681 against 95-97 % for 0.25-1 M PPO steps); held-out 92 % / 0.661 alone. Shipped as
# member 0 of training/zoo/ensemble-accel-optimal-horizon (with ppo-accel-optimal-horizon-3000; held-out 94 % / 0.663).
# dagger_accel_optimal_horizon_3000.yaml with 1.6x its demonstrations: its 3000 `optimal` tasks (seeds 1-3000)
# and 1800 more (seeds 3001-4800), each with one noisy copy, in the "horizon" observation set; 12 BC epochs
# (the data is larger) and 1 M PPO steps (the 3000-task run peaked on validation at 0.5 M and fell after).
# pkm demos --expert optimal --task random --episodes 1200 --seed 1 --only-feasible --action-mode acceleration --observation horizon --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-horizon-1200
# pkm demos --expert optimal --task random --episodes 1800 --seed 1201 --only-feasible --action-mode acceleration --observation horizon --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-horizon-1800b
# pkm demos --expert optimal --task random --episodes 1800 --seed 3001 --only-feasible --action-mode acceleration --observation horizon --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-horizon-1800c
# pkm train --algo bc --config training/configs/dagger_accel_optimal_horizon_4800.yaml --seed 0 --threads 2 --out runs/dagger-accel-optimal-horizon-4800
pkm_env/Redundant3PRRR-v0:
  dataset: [runs/data/optimal-accel-horizon-1200, runs/data/optimal-accel-horizon-1800b, runs/data/optimal-accel-horizon-1800c]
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
  bc_epochs: 12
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
  n_timesteps: !!float 1e6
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
