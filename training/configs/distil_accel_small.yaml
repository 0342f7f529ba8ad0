# A smaller student for less compute per step (issue 27: median compute per task >= 200x below optimal's):
# distil_accel_ensemble_long.yaml's DAgger distillation with training/zoo/distil-accel-ensemble (one 256x256
# network) as the teacher, into a 128x128 network from scratch (a quarter of the second layer's weights), on
# the same 4800 training tasks (seeds 1-4800); 6 rounds of 5 epochs (one more a round than from a member).
# training/zoo/distil-accel-ensemble was retired when distil-accel-replan replaced it (2026-12-25):
# git checkout 358ef80 -- training/zoo/distil-accel-ensemble restores it.
# pkm train --algo distil --config training/configs/distil_accel_small.yaml --seed 0 --threads 1 --out runs/distil-accel-small
# Shipped in commit 29ed648 and retired in the next (the zoo holds at most 8 folders): docs/history.md, "A smaller network".
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-ensemble
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5)"
  env_kwargs:
    task: random
    action_mode: acceleration
    observation: horizon
    rigidity_threshold: 0.7
    reward_weights: {low_rigidity: 4.0, termination: 400.0, min_rigidity: 300.0}
  distil_tasks: 4800
  distil_first_seed: 1
  distil_iterations: 6
  distil_epochs: 5
  distil_beta: 0.5
  distil_noise_std: 0.03
  bc_batch_size: 1024
  bc_learning_rate: !!float 1e-3
  bc_weight_decay: 0.0
  eval_episodes: 100             # best/ chosen on all 100 validation tasks, after each round
  n_timesteps: 0
  gamma: 0.99
