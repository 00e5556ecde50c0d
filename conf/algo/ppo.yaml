# Unconstrained PPO ("just RL"), same observation; it has no constraint, so tightening is none (and must be).
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: ppo
gamma: 0.99
gae_lambda: 0.95
hidden: 128
critic_lr: 1.0e-3
actor_lr: 3.0e-4
ppo_epochs: 10
clip_epsilon: 0.2
use_embedding: false
quasimetric_baseline: false
shaping: false
