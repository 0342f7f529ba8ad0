# PPO from scratch on random tasks: an rl-zoo3 hyperparameter file (section keyed by the env id).
# pkm train --algo ppo --config training/configs/ppo.yaml --seed 0 --out runs/ppo
# python -m rl_zoo3.train --algo ppo --env pkm_env/Redundant3PRRR-v0 --gym-packages pkm_env \
#     -conf training/configs/ppo.yaml --eval-freq -1 -f runs/zoo
pkm_env/Redundant3PRRR-v0:
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"
  callback:
    # the project's periodic evaluation on the validation tasks (validation.json, best/, checkpoints/)
    - training.rl_zoo.ValidationCallback:
        eval_freq: 50000        # env steps (all envs together) between evaluations on the validation tasks
        eval_episodes: 10
        checkpoint_freq: 100000
