"""Planning: the grid-optimal oracle and its cost graph, and A* with a learned quasimetric (Proposition 1)."""

from quasinav.planning.cost_graph import OBJECTIVES, CostGraph, build_cost_graph, edge_offsets
from quasinav.planning.oracle import (
    NoPathError,
    Plan,
    energy_profile,
    oracle_plan,
    path_cost,
    path_energy,
    straight_line_cost,
)
from quasinav.planning.quasimetric_astar import (
    QuasimetricAStar,
    QuasimetricPlanner,
    SearchResult,
    astar,
    calibration_factor,
)

__all__ = [
    "OBJECTIVES",
    "CostGraph",
    "build_cost_graph",
    "edge_offsets",
    "NoPathError",
    "energy_profile",
    "Plan",
    "oracle_plan",
    "path_cost",
    "path_energy",
    "straight_line_cost",
    "QuasimetricAStar",
    "QuasimetricPlanner",
    "SearchResult",
    "astar",
    "calibration_factor",
]
