# @package _global_
# Table II "w/o quasimetric embedding": no quasimetric anywhere (plain MLP critics, no shaping, no features).
algo:
  use_embedding: false
  quasimetric_baseline: false
  shaping: false
  route: none
