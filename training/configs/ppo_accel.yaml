# PPO from scratch on random tasks in the limit-aware acceleration action mode (issue 14): an rl-zoo3
# hyperparameter file (section keyed by the env id), run on the native vector env by `pkm train`.
# pkm train --algo ppo --config training/configs/ppo_accel.yaml --seed 0 --out runs/ppo_accel
pkm_env/Redundant3PRRR-v0:
  n_envs: 64
  n_timesteps: !!float 2e7
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: lookahead          # + rigidity and reach margin ahead, d kappa_inv / d zeta (docs/learning.md)
    rigidity_threshold: 0.5         # the low-rigidity term acts below 0.5 (default 0.15) ...
    # ... with 3x its default weight (the score is the minimum rigidity), and a termination penalty above the
    # discounted sum of the worst step rewards (~3.5 / (1 - gamma)), so that ending an episode early never pays
    reward_weights: {low_rigidity: 3.0, termination: 400.0}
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
  callback:
    - training.rl_zoo.ValidationCallback:
        eval_freq: 500000
        eval_episodes: 50
        checkpoint_freq: 2000000
