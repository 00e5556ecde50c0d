# @package _global_
# Control for the safety comparison: the route graph keeps a hand-set 5 deg margin inside the slope, pitch and
# roll limits (the margin the planner used to provide), so its effect can be reported beside CPO's learned one.
algo:
  route_margin_deg: 5.0
