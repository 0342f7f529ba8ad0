# Tried on 2026-12-23 and not shipped: on validation it did not beat ppo-accel-minrig (docs/learning.md,
# "A longer horizon": 96-97 % at 0.627-0.640 against 97 % at 0.647; 400 training tasks up to 93 % against 88 %).
# PPO fine-tuning of the shipped ppo-accel-minrig policy (issue 14) in the "horizon" observation set
# (docs/environment.md): the 43 "lookahead" entries it was trained on plus 6 that show the worst pose of the
# whole rest of the path for the zeta held where it is (the lookahead preview ends 0.4 s ahead; the
# singularity crossings that make most of its failures need a longer warning under the acceleration limits).
# The network is widened: the first layers' weights of the 6 new entries start at 0, so training starts from
# exactly the saved policy; their normalisation statistics are measured on the training envs driven by it.
# Reward, curriculum and update sizes as training/configs/ppo_accel_hard.yaml (hard paths first).
# pkm train --algo ppo --config training/configs/ppo_accel_horizon.yaml --seed 7 --out runs/ppo_accel_horizon
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/ppo-accel-minrig
  n_envs: 64
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 1000.0, min_rigidity: 300.0, effort: 30.0}
    task_sampling: {bound_below: 0.55, share: 0.5}
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  eval_freq: 250000
  eval_episodes: 50
  checkpoint_freq: 1000000
