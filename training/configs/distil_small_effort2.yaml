# Issue 27, the compute target (median compute per task >= 200x below optimal's): distil_accel_small.yaml's
# DAgger distillation into a 128x128 network from scratch (a quarter of the second layer's weights), with
# the then best single network, training/zoo/distil-accel-replan-effort2 (retired: git checkout dedc34d --
# training/zoo/distil-accel-replan-effort2 restores it), as the teacher; the same 4800 training
# tasks (seeds 1-4800), 6 rounds of 5 epochs, best/ on the 100 validation tasks.
# Run once (16 min on one core): validation (100 tasks) 59 % after round 0 (the teacher's rollouts alone), then
# 95, 98, 94, 98 (round 4, best/: 98 % / 0.682), 96, 98 %; on the 1000 validation tasks 95.6 % / 0.635 (the start
# of distil_small_effort2_replan.yaml, which continued it; not shipped itself).
# pkm train --algo distil --config training/configs/distil_small_effort2.yaml --seed 0 --threads 1 --out runs/distil-small-effort2
pkm_env/Redundant3PRRR-v0:
  distil_teacher: training/zoo/distil-accel-replan-effort2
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
