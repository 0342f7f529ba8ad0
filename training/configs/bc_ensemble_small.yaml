# An ensemble of 5 behaviour-cloned PPO MlpPolicies (mean action) from ddp-effort demonstrations planned with
# rho=0.85 (effort penalties from 85 % of the limits: a margin for the clone's errors). No fine-tuning.
# pkm demos --expert ddp-effort --task random --episodes 300 --seed 0 --only-feasible --option rho=0.85 --out runs/data/ddp-effort-rho085-random
# pkm train --algo bc --config training/configs/bc_ensemble.yaml --seed 0 --out runs/bc-ens128
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/ddp-effort-rho085-random
  bc_ensemble: 5
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-3.0)"
  env_kwargs: "dict(task='random')"
  bc_normalize: identity    # the env's observations are O(1) already; 'fit' standardises them (worse: see docs)
  bc_ignore_obs: [26, 27, 28, 29, 30, 31]   # the last-step effort ratios: a feedback loop the clone misreads
  bc_epochs: 30
  bc_batch_size: 256
  bc_learning_rate: !!float 1e-3
  bc_weight_decay: 0.0
  bc_validation_fraction: 0.1
  bc_value_coef: 0.5
  eval_episodes: 20
  dagger_iterations: 0
  # PPO fine-tuning (only when n_timesteps > 0)
  n_timesteps: 0
  n_envs: 16
  n_steps: 256
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-5
  clip_range: 0.1
  ent_coef: 0.0
  eval_freq: 50000
  checkpoint_freq: 100000
