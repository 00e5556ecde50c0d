# @package _global_
# The README's main job (quasinav-demo, 2-3 minutes on 2 cores): a short QuasiNav training on the hill scenario in the twin,
# evaluated in PyBullet on held-out terrains. It keeps the planner's hand-set 5 deg safety margin (ablation=safe_margin):
# without it the constraint binds, and at this budget CPO's recovery steps lose the goal (results/safety/).
defaults:
  - override /ablation: safe_margin
experiment: demo
iterations: 15
algo:
  target_kl: 0.05
checkpoint_every: 4
env:
  backend: twin
  num_envs: 32
  max_steps: 600
eval:
  backend: pybullet
  episodes: 10
  max_steps: 600
