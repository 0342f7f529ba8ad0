# Plain behaviour cloning in action_mode="acceleration" (the baseline of dagger_accel.yaml: the same
# demonstrations and network, no DAgger rounds). No run-time filter.
# pkm demos --expert ddp-effort --task random --episodes 130 --seed 0 --only-feasible --action-mode acceleration --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/ddp-effort-accel-random
# pkm train --algo bc --config training/configs/bc_accel.yaml --seed 0 --out runs/bc-accel
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/ddp-effort-accel-random
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-3.0)"
  env_kwargs: "dict(task='random', action_mode='acceleration')"
  bc_normalize: identity
  bc_ignore_obs: [26, 27, 28, 29, 30, 31]
  bc_epochs: 30
  bc_batch_size: 256
  bc_learning_rate: !!float 1e-3
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.1
  bc_value_coef: 0.5
  eval_episodes: 20
  dagger_iterations: 0
  n_timesteps: 0
  n_envs: 1
