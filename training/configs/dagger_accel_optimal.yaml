# Behaviour cloning then DAgger in action_mode="acceleration", no run-time filter, as dagger_accel.yaml but with
# the optimal planner (issue 13: the most rigid feasible plan, median peak effort ratio 0.51 on the held-out
# tasks against ddp-effort's 0.97) as the expert: the same tracking-law relabels (u + K (x - x_ref)) around each
# demonstration and DART noise; selection on validation seeds 9000-9019 (success + 0.5 min rigidity).
# pkm demos --expert optimal --task random --episodes 130 --seed 0 --only-feasible --action-mode acceleration --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/optimal-accel-random
# pkm train --algo bc --config training/configs/dagger_accel_optimal.yaml --seed 0 --out runs/dagger-accel-optimal
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/optimal-accel-random
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-3.0)"
  env_kwargs: "dict(task='random', action_mode='acceleration')"
  bc_normalize: identity    # the env's observations are O(1) already
  bc_ignore_obs: [26, 27, 28, 29, 30, 31]   # the last-step effort ratios: a feedback loop the clone misreads
  bc_epochs: 30
  bc_batch_size: 256
  bc_learning_rate: !!float 1e-3
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.1
  bc_value_coef: 0.5
  eval_episodes: 20
  dagger_iterations: 10
  dagger_epochs: 5
  dagger_tracking_time_s: 0.2    # [s] omega = 2 / tau of the tracking law
  dagger_beta: 0.0
  dagger_noise_std: 0.03         # DART: std of the noise on the executed actions (action units)
  n_timesteps: 0                 # no PPO fine-tuning
  n_envs: 1
