# @package _global_
# Control: the same planner-in-the-loop on the same safe graph, but routes by length, with no cost model.
# What QuasiNav gains over this comes from the learned quasimetric, not from the graph's safety structure.
algo:
  route: distance
