"""The grid-optimal oracle: exact shortest paths on the directed cost graph, and the straight route.

"Grid-optimal", not "optimal": a 16-connected grid restricts headings to 16 directions, so the continuous
optimum may be a few percent cheaper (every heading lies within atan(1/2)/2 = 13.3 deg of a grid direction, so a
straight move is at most 1/cos(13.3 deg) - 1 = 2.7 % longer on the grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csgraph

from quasinav.costs.energy import EnergyModel
from quasinav.costs.scenario_costs import Transition
from quasinav.planning.cost_graph import CostGraph, build_cost_graph, with_margin
from quasinav.terrain.scenarios import Scenario

__all__ = ["Plan", "oracle_plan", "margin_plan", "straight_line_cost", "energy_profile", "path_energy", "path_cost",
           "NoPathError"]


class NoPathError(RuntimeError):
    """Raised when the goal cannot be reached through safe cells."""


@dataclass(frozen=True)
class Plan:
    """An oracle route: ``cells`` (K, 2) map indices, ``waypoints`` (K, 2) metres, ``cost`` (the planner's
    objective summed over graph edges), ``energy`` (J, the path integrated like any other route) and
    ``length`` (m, horizontal)."""

    cells: np.ndarray
    waypoints: np.ndarray
    cost: float
    energy: float
    length: float


def _segments(scenario: Scenario, waypoints: np.ndarray, step: float | None) -> Transition:
    """Split a polyline into pieces no longer than ``step`` and describe each piece as a Transition."""
    t = scenario.terrain
    step = t.resolution / 2 if step is None else step
    pts = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step))
        pts.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    pts = np.concatenate(pts)
    z = t.height_at(pts[:, 0], pts[:, 1])
    d = np.diff(pts, axis=0)
    mid = 0.5 * (pts[1:] + pts[:-1])
    heading = np.arctan2(d[:, 1], d[:, 0])
    phi = np.zeros(len(d)) if scenario.grain is None else t.sample(scenario.grain, mid[:, 0], mid[:, 1])
    return Transition(
        dd=np.hypot(d[:, 0], d[:, 1]),
        dz=np.diff(z),
        crr=t.sample(t.rolling_resistance, mid[:, 0], mid[:, 1]).astype(np.float64),
        v_soil=t.sample(t.nominal_speed, mid[:, 0], mid[:, 1]).astype(np.float64),
        heading=heading,
        phi=phi,
    )


def energy_profile(scenario: Scenario, waypoints, step: float | None = None, model: EnergyModel | None = None):
    """Per-piece analytic energy (J) and rise (m) of a polyline driven at nominal speed, in pieces of ``step`` m."""
    tr = _segments(scenario, np.asarray(waypoints, dtype=np.float64), step)
    crr = tr.crr if scenario.grain is None else tr.crr * scenario.costs.direction_factor(tr.heading, tr.phi)
    return (model or EnergyModel()).segment_energy(tr.dd, tr.dz, crr), tr.dz


def path_energy(scenario: Scenario, waypoints, step: float | None = None, model: EnergyModel | None = None) -> float:
    """Analytic energy (J) of driving a polyline at nominal speed, integrated in pieces of ``step`` metres."""
    return float(np.sum(energy_profile(scenario, waypoints, step, model)[0]))


def path_cost(scenario: Scenario, waypoints, step: float | None = None) -> float:
    """The scenario's paper cost summed along a polyline."""
    tr = _segments(scenario, np.asarray(waypoints, dtype=np.float64), step)
    return float(np.sum(scenario.costs.cost(scenario.name, tr)))


def straight_line_cost(terrain, start, goal, scenario: Scenario) -> float:
    """Energy (J) of the naive straight route from ``start`` to ``goal`` (metres), unsafe cells included."""
    if terrain is not scenario.terrain:
        raise ValueError("terrain must be scenario.terrain (the straight route is priced with the scenario's fields)")
    return path_energy(scenario, np.array([start, goal], dtype=np.float64))


def oracle_plan(
    terrain,
    start,
    goal,
    scenario: Scenario,
    objective: str = "energy",
    connectivity: int = 16,
    graph: CostGraph | None = None,
) -> Plan:
    """Exact cheapest route on the directed 16-connected grid (Dijkstra, scipy.sparse.csgraph).

    ``start`` and ``goal`` are (x, y) in metres and snap to their nearest cells. Pass a prebuilt ``graph``
    to plan many queries on one map. Raises :class:`NoPathError` if the goal is unreachable and
    ValueError if start or goal is off the map or on an unsafe cell.

    Example:
        >>> from quasinav.terrain import make_scenario
        >>> sc = make_scenario("hill", seed=0)
        >>> plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        >>> bool(plan.energy <= straight_line_cost(sc.terrain, sc.start, sc.goal, sc))
        True
    """
    if terrain is not scenario.terrain:
        raise ValueError("terrain must be scenario.terrain")
    for name, p in (("start", start), ("goal", goal)):
        if not terrain.in_bounds(*p):
            raise ValueError(f"{name} {tuple(p)} lies outside the map extent {terrain.extent}")
    graph = graph or build_cost_graph(scenario, objective, connectivity)
    s, g = graph.node_of(*start, terrain), graph.node_of(*goal, terrain)
    for name, node, p in (("start", s, start), ("goal", g, goal)):
        if not graph.safe[node]:
            raise ValueError(f"{name} {tuple(p)} lies on an unsafe or obstacle cell")
    dist, pred = csgraph.dijkstra(graph.matrix, indices=s, return_predecessors=True, min_only=False)
    if not np.isfinite(dist[g]):
        raise NoPathError(f"no safe route from {tuple(start)} to {tuple(goal)} on {scenario.name!r}")
    return _route_plan(scenario, graph, pred, s, g, float(dist[g]))


def _route_plan(scenario: Scenario, graph: CostGraph, pred: np.ndarray, s: int, g: int, cost: float,
                start=None, goal=None) -> Plan:
    """The :class:`Plan` of the route ``s -> g`` that Dijkstra's predecessors ``pred`` give; with world points
    ``start`` and ``goal``, also the straight legs from one and to the other (``energy`` and ``length`` include
    them)."""
    nodes = [g]
    while nodes[-1] != s:
        nodes.append(pred[nodes[-1]])
    nodes = np.array(nodes[::-1])
    cells = np.stack([nodes // graph.shape[1], nodes % graph.shape[1]], axis=-1) * graph.stride
    waypoints = graph.xy[nodes]
    if start is not None:
        waypoints = np.vstack([start, waypoints, goal])
        waypoints = waypoints[np.r_[True, np.linalg.norm(np.diff(waypoints, axis=0), axis=1) > 1e-9]]  # no empty legs
    length = float(np.sum(np.linalg.norm(np.diff(waypoints, axis=0), axis=-1)))
    return Plan(cells, waypoints, cost, path_energy(scenario, waypoints), length)


def margin_plan(scenario: Scenario, start, goal, margin_deg: float) -> Plan:
    """The cheapest route (true energy) on the grid a planner keeping ``margin_deg`` inside the slope, pitch and
    roll limits searches: the best any route under that margin can do, to tell the margin's detour from the
    driving in an episode's excess over :func:`oracle_plan`.

    It runs from ``start``'s cell (or, if the margin drops it, the nearest cell it keeps) to ``goal``'s cell (or
    the reachable cell nearest it); the straight legs from ``start`` and to ``goal`` are part of the route (the
    robot must drive them) and of its ``energy`` (``cost`` is the graph's part only).

    Example:
        >>> from quasinav.terrain import make_scenario
        >>> sc = make_scenario("hill", seed=0)
        >>> tight, free = margin_plan(sc, sc.start, sc.goal, 5.0), oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        >>> bool(tight.energy >= free.energy)
        True
    """
    tightened = with_margin(scenario, margin_deg)
    graph = build_cost_graph(tightened)
    start, goal = np.asarray(start, np.float64)[:2], np.asarray(goal, np.float64)[:2]
    leaves = np.diff(graph.matrix.indptr) > 0  # cells with an edge out
    if not leaves.any():
        raise NoPathError(f"no cell keeps a {margin_deg} deg margin on {scenario.name!r}")

    def snap(point, allowed):  # the point's own cell if allowed, else the nearest allowed one
        own = graph.node_of(*point, scenario.terrain)
        if allowed[own]:
            return own
        candidates = np.flatnonzero(allowed)
        return candidates[np.argmin(np.linalg.norm(graph.xy[candidates] - point, axis=1))]

    s = snap(start, leaves)
    dist, pred = csgraph.dijkstra(graph.matrix, indices=s, return_predecessors=True)
    g = snap(goal, np.isfinite(dist))
    return _route_plan(scenario, graph, pred, s, g, float(dist[g]), start, goal)
