# PPO fine-tuning of the shipped ppo-accel policy (issue 14): its weights and observation statistics are the
# start (`init_policy`), the observations and actions the same (acceleration mode, lookahead set); the
# reward asks more of the minimum rigidity (the low-rigidity term from 0.7 instead of 0.5, weight 4), at a
# lower constant learning rate. Our own trainer (training/train.py), not rl-zoo3's manager, so the periodic
# validation keys are top-level here.
# pkm train --algo ppo --config training/configs/ppo_accel_finetune.yaml --seed 1 --out runs/ppo_accel_ft
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/ppo-accel
  n_envs: 64
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: lookahead
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0}
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  eval_freq: 250000
  eval_episodes: 50
  checkpoint_freq: 1000000
