# Tried on 2026-12-24, not shipped: on the 100 validation tasks run on sampled robots the start scored 93 % /
# 0.688 and PPO 91, 91, 92, 90, 87 % at 0.1-0.5 M steps (best/ = the start; 2 minutes of training).
# Issue 29, item 3: PPO fine-tuning of training/zoo/distil-accel-ensemble on sampled true robots (model_error=0.1,
# pkm_env.model_error: every group +-10 %; the controller's side, i.e. the acceleration mode's interval, keeps the
# nominal model), with the PPO settings of ppo_distil_accel_ensemble.yaml; single envs (the vector env has no model
# error). best/ is chosen on the 100 validation tasks run on sampled robots (their seeds from the task seed).
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo ppo --config training/configs/ppo_distil_robust.yaml --seed 0 --threads 2 --out runs/ppo-distil-robust
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/distil-accel-ensemble
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
    model_error: 0.1
  eval_episodes: 100
  n_timesteps: !!float 5e5
  n_envs: 32
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  eval_freq: 100000
  checkpoint_freq: 500000
