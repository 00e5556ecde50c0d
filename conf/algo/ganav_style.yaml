# GANav-inspired class-cost planner (not GANav, Guan et al. 2022): the map's *true* soil classes (a perfect
# segmentation: GANav's own contribution, the segmentation network, is not tested) grouped into navigability
# levels and priced by a fixed table (quasinav.planning.class_cost), Dijkstra on the safe graph, followed by the
# same pure-pursuit controller as every method. Nothing learns: quasinav-train goes straight to evaluation.
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: ganav_style
route: class_cost
pursuit_prior: true
use_embedding: false
quasimetric_baseline: false
shaping: false
