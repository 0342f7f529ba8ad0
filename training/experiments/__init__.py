"""Experiments that shipped nothing: learning under the lookahead shield (see ``docs/results.md``).

Kept so that the results recorded in ``docs/results.md`` ("Learning under the shield") and
``training/evaluations/shielded-rl-sweep.jsonl`` can be reproduced; no shipped policy, no report entry
and no ``pkm`` sub-command depends on them.

- :mod:`training.experiments.shielded_ppo`: PPO fine-tuning of a clone member inside
  :class:`baselines.shielded_env.ShieldedEnv` (``python -m training.experiments.shielded_ppo``);
- :mod:`training.experiments.assemble_ensemble`: single-model policy folders into one ensemble folder;
- :mod:`training.experiments.shield_demos`: a shielded policy's executed commands as a Minari dataset
  (self-distillation).

On validation none did better than the shipped shielded ensemble (92-95 % feasible against 95 %).
"""
