# @package _global_
# Privileged reference: the planner-in-the-loop with the true energy as edge costs (what a quasimetric that
# had learned the energy exactly would give the route; not a bound on the whole agent's results).
algo:
  route: oracle
