# Tried on 2026-12-24 and not shipped (docs/history.md, "PPO from scratch in the horizon set"): validation 94 %
# / 0.675 at best (6 M steps), test set 88.4 % [86.3, 90.2], below ppo-accel-minrig's 89.5 %.
# PPO from scratch (no demonstrations, no init policy) in the limit-aware acceleration mode with the "horizon"
# observation set (issue 27, item 3): ppo_accel.yaml's updates, with the reward of the shipped ppo-accel-minrig
# (ppo_accel_minrig300.yaml: the episode's SPEC minimum rigidity paid step by step, w = 300; the low-rigidity
# term from 0.7, weight 4; termination 400) from the first step instead of as a fine-tuning, for 10 M steps.
# pkm train --algo ppo --config training/configs/ppo_accel_horizon_scratch.yaml --seed 11 --threads 2 --out runs/ppo_accel_horizon_scratch
pkm_env/Redundant3PRRR-v0:
  n_envs: 64
  n_timesteps: !!float 1e7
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
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  eval_freq: 1000000
  eval_episodes: 50
  checkpoint_freq: 2000000
