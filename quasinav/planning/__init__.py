"""Planning: the grid-optimal oracle and its cost graph, and A* with a learned quasimetric (Proposition 1)."""

from quasinav.planning.cost_graph import OBJECTIVES, CostGraph, build_cost_graph, edge_offsets, with_margin
from quasinav.planning.oracle import (
    NoPathError,
    Plan,
    energy_profile,
    margin_plan,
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
    "with_margin",
    "NoPathError",
    "energy_profile",
    "Plan",
    "margin_plan",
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
