# @package _global_
# QuasiNav: CPO + adaptive tightening + an online quasimetric (features, value baseline, shaping, routes).
# Its quasimetric sees the terrain (soil, roughness, slope, normal, grain, read from the map at s and at the
# graph's nodes: a privilege) and compares pairs in the first state's frame, fitted to driven segments' energy
# (quasimetric.inputs/frame/loss; results/quasimetric_routes/). The baselines keep the schema's defaults
# (world position, QRL's cost loss).
algo:
  name: quasinav
  gamma: 0.99
  gae_lambda: 0.95
  cost_limit: 0.02
  target_kl: 0.01
  hidden: 128
  critic_lr: 1.0e-3
  critic_epochs: 10
  use_embedding: true
  quasimetric_baseline: true
  shaping: true
  route: learned
quasimetric:
  inputs: terrain
  frame: local
  loss: segment
  updates_per_iter: 200
