# Behaviour cloning then DAgger in action_mode="acceleration" (the limit-aware mode: the force, speed and stroke
# limits hold by construction), no run-time filter. Labels: the ddp-effort expert's accelerations mapped back
# through the env's action map (pkm demos --action-mode acceleration); DAgger relabels the states the clone
# visits with a critically damped tracking law around each demonstration (u + K (x - x_ref): tube-guided
# labels, no replanning), with DART noise on the executed actions. Selection on validation seeds 9000-9099:
# the clone and every DAgger round are evaluated there, `best/` keeps the best (success + 0.5 min rigidity).
# Tried (20 validation tasks, then held-out): tau 0.15 s, noise 0.1, 4 rounds: best round 2, validation
# 100 % / 0.508, held-out 86 % / 0.493; tau 0.2 s, noise 0.03, 6 rounds: 95 % / 0.549, held-out 88 % / 0.535;
# these settings (10 rounds, 20 min on the loaded 2-core machine): best round 7, validation 95 % / 0.576,
# held-out 88 % / 0.534, both benchmark tasks feasible. The clone alone (round 0): 65 % / 0.236 on validation.
# pkm demos --expert ddp-effort --task random --episodes 130 --seed 0 --only-feasible --action-mode acceleration --noise 0.15 --noisy-copies 1 --option tracking_time_s=0.1 --workers 2 --out runs/data/ddp-effort-accel-random
# pkm train --algo bc --config training/configs/dagger_accel.yaml --seed 0 --out runs/dagger-accel
pkm_env/Redundant3PRRR-v0:
  dataset: runs/data/ddp-effort-accel-random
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
