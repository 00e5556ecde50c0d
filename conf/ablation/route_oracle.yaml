# @package _global_
# Privileged reference: the planner-in-the-loop with the true energy as edge costs (an upper bound on what
# a perfectly learned quasimetric could give the route).
algo:
  route: oracle
