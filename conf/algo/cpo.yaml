# Plain CPO (Achiam et al., 2017) on the same features: no quasimetric, no route, and the raw limit (no adaptive
# tightening; add tightening=<kind> to give it one).
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: cpo
gamma: 0.99
gae_lambda: 0.95
cost_limit: 0.02
target_kl: 0.01
hidden: 128
critic_lr: 1.0e-3
critic_epochs: 10
use_embedding: false
quasimetric_baseline: false
shaping: false
