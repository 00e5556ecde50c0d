"""Planning: the grid-optimal oracle and its cost graph."""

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
]
