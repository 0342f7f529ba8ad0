# Tried on 2026-12-20 and not shipped: on validation it did not beat ppo-accel-minrig (docs/learning.md,
# "Hard paths first": 97 % at 0.630-0.640 against 97 % at 0.647; 400 training tasks 91 % against 88 %).
# PPO fine-tuning of the shipped ppo-accel-minrig policy (issue 14) on a curriculum of hard paths: on 400
# training tasks of the bank (`python -m training.task_difficulty training/zoo/ppo-accel-minrig`) it succeeds on
# 66-67 % of those whose start branch allows little rigidity (branch_bound < 0.55: a fifth of the bank, so a
# fifth of the training episodes) against 93-97 % above 0.65. `task_sampling` (docs/environment.md) draws half of the
# episodes from those tasks and the rest uniformly (60 % hard in all). Those failures cross a type II
# singularity, which the reward of ppo_accel_minrig300.yaml hardly sees (the running minimum of kappa_inv is
# already near 0 there, the low-rigidity term pays 4 per step): the effort-excess term (weight 30, up to
# -270 per step at the capped ratio 10) prices the efforts that blow up around the crossing, and the
# termination weight 1000 keeps ending the episode dearer than that.
# Updates larger than ppo_accel_minrig300.yaml's (learning rate 3e-4, clip 0.2, 10 epochs): with 1e-4 / 0.1 / 5
# the approximate KL per update was ~0.001 and 3 M steps left the policy where it started.
# The evaluation resets to explicit task seeds, so the sampling changes the training distribution only.
# pkm train --algo ppo --config training/configs/ppo_accel_hard.yaml --seed 5 --out runs/ppo_accel_hard
pkm_env/Redundant3PRRR-v0:
  init_policy: training/zoo/ppo-accel-minrig
  n_envs: 64
  n_timesteps: !!float 6e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: lookahead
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
