# @package _global_
# Table II "w/o adaptive constraint tightening": the raw limit d_k = delta, i.e. the tightening choice `none`
# (one spelling: the run's config and folder name say tightening=none).
defaults:
  - override /tightening: none
