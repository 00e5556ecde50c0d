# @package _global_
# Control for Table II: no planner, the quasimetric kept (features, value baseline, shaping on d(s, g)); the
# pursuit prior aims at the goal. Against `full` it measures the planner; against `no_embedding` the embedding.
algo:
  route: none
