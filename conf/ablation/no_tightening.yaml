# @package _global_
# Table II "w/o adaptive constraint tightening": the raw limit d_k = delta.
tightening:
  kind: none
