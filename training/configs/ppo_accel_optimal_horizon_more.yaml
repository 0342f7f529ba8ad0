# 2026-12-23 (docs/learning.md, "A longer horizon"): its best/ (0.25 M steps) 98 % / 0.654 on the 100
# validation tasks against ppo-accel-minrig's 97 % / 0.647, shipped as training/zoo/ppo-accel-optimal-horizon
# (held-out 90 % / 0.610).
# 2 M more PPO steps for the result of training/configs/dagger_accel_optimal_horizon.yaml (run that first: its
# output folder runs/dagger-accel-optimal-horizon is this config's init_policy), with the same reward and
# updates as its PPO stage: its validation curve still rose at its end (issue 14).
# pkm train --algo ppo --config training/configs/ppo_accel_optimal_horizon_more.yaml --seed 1 --threads 2 --out runs/ppo-accel-optimal-horizon-more
pkm_env/Redundant3PRRR-v0:
  init_policy: runs/dagger-accel-optimal-horizon
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  eval_freq: 250000
  eval_episodes: 50
  checkpoint_freq: 500000
