# Reference rows: a fixed planner followed by pure pursuit, nothing learned (quasinav.agent.algorithms.pursuit).
#   algo.route=oracle    the grid-optimal oracle route (true energy model: the practical limit)
#   algo.route=distance  the shortest safe path (energy-blind)
#   algo.route=none      the straight line to the goal
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: pursuit
route: oracle
pursuit_prior: true
use_embedding: false
quasimetric_baseline: false
shaping: false
