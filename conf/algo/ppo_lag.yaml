# PPO-Lagrangian: first-order constrained baseline, on the raw limit (add tightening=<kind> to tighten it as
# CPO's is).
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: ppo_lag
gamma: 0.99
gae_lambda: 0.95
cost_limit: 0.02
hidden: 128
critic_lr: 1.0e-3
actor_lr: 3.0e-4
ppo_epochs: 10
clip_epsilon: 0.2
lagrangian_lr: 0.05
use_embedding: false
quasimetric_baseline: false
shaping: false
