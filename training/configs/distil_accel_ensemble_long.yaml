# distil_accel_ensemble.yaml with 6 rounds of 4 epochs (its 4 rounds of 3 left the fit still improving: train and
# validation loss equal, 0.0061 and 0.0060, falling by 0.0007 a round).
# One network distilled from training/zoo/ensemble-accel-optimal-horizon (the mean action of two networks,
# held-out 94 % / 0.663 at about twice a single network's inference time): DAgger with the ensemble as the
# teacher (baselines/distillation.py) on the 4800 training tasks its members learned on (seeds 1-4800).
# Round 0 rolls out the teacher, rounds 1-5 the student mixed with the teacher with probability 0.5 ** round,
# all with DART noise 0.03 on the executed actions; every visited state is labelled with the teacher's action.
# The student starts from the ensemble's member ppo-accel-optimal-horizon-3000 (its weights and normaliser).
# Shipped as training/zoo/distil-accel-ensemble, retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo distil --config training/configs/distil_accel_ensemble_long.yaml --seed 0 --threads 2 --out runs/distil-accel-ensemble-long
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/ensemble-accel-optimal-horizon
  init_policy: training/zoo/ppo-accel-optimal-horizon-3000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  distil_tasks: 4800
  distil_first_seed: 1
  distil_iterations: 6
  distil_epochs: 4
  distil_beta: 0.5
  distil_noise_std: 0.03
  bc_batch_size: 1024
  bc_learning_rate: !!float 3e-4
  bc_weight_decay: 0.0
  eval_episodes: 100             # best/ chosen on all 100 validation tasks, after each round
  n_timesteps: 0
  gamma: 0.99
