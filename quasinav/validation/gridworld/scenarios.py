"""The three QuasiNav scenarios' cost models, sampled on a coarse grid, as :class:`GridWorld` s."""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import connected_components

from quasinav.validation.gridworld.world import GridWorld
from quasinav.planning import build_cost_graph
from quasinav.terrain import SCENARIO_NAMES, make_scenario

SCENARIOS = SCENARIO_NAMES


def scenario_world(
    name: str, *, stride: int = 8, objective: str = "scenario", connectivity: int = 16, seed: int = 0
) -> GridWorld:
    """The scenario's directed cost graph on every ``stride``-th map sample.

    Restricted to its largest strongly connected component (unsafe cells have no edges) and
    rescaled to a mean edge cost of 1 (rankings, correlations and potential fits are
    scale-free; the losses expect steps of about unit cost).
    """
    graph = build_cost_graph(
        make_scenario(name, seed=seed), objective=objective, connectivity=connectivity, stride=stride
    )
    _, labels = connected_components(graph.matrix, directed=True, connection="strong")
    keep = np.flatnonzero(labels == np.bincount(labels).argmax())
    sub = graph.matrix[keep][:, keep].tocoo()
    cost = sub.data / sub.data.mean()
    return GridWorld.from_edges(f"{name}/{objective}", graph.xy[keep], sub.row, sub.col, cost)
