# PPO fine-tuning of training/zoo/distil-accel-ensemble with the reward term reach_margin (weight 10: up to -10
# per step as a chain's reach margin falls from 1 cm to 0), since 6 of its 7 held-out failures are `unreachable`
# terminations; otherwise ppo_distil_accel_ensemble.yaml. Tried on 2026-12-24, not shipped: validation fell at every
# checkpoint (docs/learning.md, "A longer horizon"). best/ chosen on all 100 validation tasks, round 0
# being the distilled network.
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo ppo --config training/configs/ppo_distil_accel_reach.yaml --seed 0 --threads 2 --out runs/ppo-distil-accel-reach
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/distil-accel-ensemble
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0, reach_margin: 10.0}
  eval_episodes: 100
  n_timesteps: !!float 1e6
  n_envs: 64
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  eval_freq: 250000
  checkpoint_freq: 500000
