# Tried on 2026-12-25 and not shipped (docs/history.md, "PPO from scratch in the horizon set"): validation at best
# 96 % / 0.652 (2 M steps, the start 96 % / 0.651), test set 88.7 % / 0.588 (the start's best/ 88.4 % / 0.587).
# RL from scratch, longer and with a curriculum (issue 27, item 3): the stop-34 run of
# ppo_accel_horizon_scratch.yaml (10 M steps, no demonstrations, no init policy; test set 88.4 %) continued by
# 7 M more PPO steps from its final policy, still with no demonstrations: half of the drawn tasks from the
# bank's hard paths (branch bound < 0.55, as ppo_accel_hard.yaml), the same reward, a constant learning rate
# of 1e-4, the trainer validating on all 100 validation tasks every 1 M steps.
# pkm train --algo ppo --config training/configs/ppo_accel_horizon_scratch.yaml --seed 11 --threads 2 --out runs/ppo_accel_horizon_scratch
# pkm train --algo ppo --config training/configs/ppo_accel_horizon_scratch_hard.yaml --seed 12 --threads 2 --out runs/ppo_accel_horizon_scratch_hard
pkm_env/Redundant3PRRR-v0:
  init_policy: runs/ppo_accel_horizon_scratch
  n_envs: 64
  n_timesteps: !!float 7e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
    task_sampling: {bound_below: 0.55, share: 0.5}
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  eval_freq: 1000000
  eval_episodes: 100
  checkpoint_freq: 2000000
