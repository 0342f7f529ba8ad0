# Tried on 2026-12-23 and not shipped (docs/learning.md, "A longer horizon": 97 % at 0.644-0.645 on validation
# against ppo-accel-minrig's 97 % at 0.647; 400 training tasks 90-91 % at 0.564-0.565 against 88 % at 0.560).
# Second stage after training/configs/ppo_accel_horizon.yaml (issue 14; run that first: its output folder
# runs/ppo_accel_horizon is this config's init_policy): PPO fine-tuning of that run's final
# policy (5 M steps, "horizon" observation set) with ppo_accel_minrig300.yaml's reward (termination 400, no
# effort change) on uniformly drawn paths (no task_sampling), with updates between the two configs' sizes:
# the hard-path stage raised the success on training tasks and lowered the rigidity on the easy ones.
# pkm train --algo ppo --config training/configs/ppo_accel_horizon_minrig.yaml --seed 8 --out runs/ppo_accel_horizon_minrig
pkm_env/Redundant3PRRR-v0:
  init_policy: runs/ppo_accel_horizon
  n_envs: 64
  n_timesteps: !!float 3e6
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
  n_epochs: 8
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1.5e-4
  clip_range: 0.15
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  eval_freq: 250000
  eval_episodes: 50
  checkpoint_freq: 1000000
