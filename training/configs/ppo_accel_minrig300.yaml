# PPO fine-tuning of the shipped ppo-accel policy (issue 14) with the episode's minimum rigidity in the
# reward: the term `min_rigidity` (w = 300) pays the fall of the running minimum of kappa_inv step by step,
# so that an episode's sum is -300 (kappa_inv(0) - min_rigidity), the SPEC score itself; besides, as
# ppo_accel_finetune.yaml, the low-rigidity term from 0.7 (weight 4) and a lower constant learning rate.
# The start is training/zoo/ppo-accel (`init_policy`: its weights and observation statistics; the same
# observations and actions). Our own trainer (training/train.py): the periodic validation keys are top-level.
# pkm train --algo ppo --config training/configs/ppo_accel_minrig300.yaml --seed 3 --out runs/ppo_accel_minrig300
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/ppo-accel
  n_envs: 64
  n_timesteps: !!float 4e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: lookahead
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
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
