# The uniformly random policy (quasinav.agent.algorithms.random_policy): the floor. Nothing learns.
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: random
route: none
use_embedding: false
quasimetric_baseline: false
shaping: false
