# @package _global_
# The small Table II ablation of the closing note: 3 variants x 2 seeds on the hill, the main job's budget.
#   quasinav-train -m experiment=ablation_small hydra/launcher=local
experiment: ablation_small
iterations: 15
algo:
  target_kl: 0.05
checkpoint_every: 5
env:
  backend: twin
  num_envs: 32
  max_steps: 600
eval:
  backend: pybullet
  episodes: 10
  max_steps: 600
hydra:
  sweeper:
    params:
      ablation: full,no_embedding,no_tightening
      seed: 0,1
