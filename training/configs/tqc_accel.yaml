# TQC (sb3-contrib) from scratch on random tasks in the limit-aware acceleration action mode (issue 14): an rl-zoo3
# hyperparameter file (section keyed by the env id), run on the native vector env by `pkm train`.
# pkm train --algo tqc --config training/configs/tqc_accel.yaml --seed 0 --out runs/tqc_accel
pkm_env/Redundant3PRRR-v0:
  n_envs: 16
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: lookahead
    rigidity_threshold: 0.5
    reward_weights: {low_rigidity: 3.0, termination: 400.0}
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, n_quantiles=25)"
  callback:
    - training.rl_zoo.ValidationCallback:
        eval_freq: 250000
        eval_episodes: 50
        checkpoint_freq: 1000000
