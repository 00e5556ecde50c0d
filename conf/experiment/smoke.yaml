# @package _global_
# Tiny budgets for tests and CI.
experiment: smoke
iterations: 2
checkpoint_every: 1
env:
  num_envs: 2
  max_steps: 20
eval:
  episodes: 2
  max_steps: 20
  backend: twin
quasimetric:
  updates_per_iter: 2
  batch_size: 32
algo:
  critic_epochs: 2
  ppo_epochs: 2
