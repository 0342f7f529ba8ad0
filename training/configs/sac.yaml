# SAC from scratch on random tasks: an rl-zoo3 hyperparameter file (section keyed by the env id).
# pkm train --algo sac --config training/configs/sac.yaml --seed 0 --out runs/sac
# python -m rl_zoo3.train --algo sac --env pkm_env/Redundant3PRRR-v0 --gym-packages pkm_env \
#     -conf training/configs/sac.yaml --eval-freq -1 -f runs/zoo
pkm_env/Redundant3PRRR-v0:
  n_envs: 4
  n_timesteps: !!float 6e4
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
  callback:
    - training.rl_zoo.ValidationCallback:
        eval_freq: 20000
        eval_episodes: 10
        checkpoint_freq: 20000
