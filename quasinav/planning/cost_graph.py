"""The directed, asymmetric grid graph over a scenario's terrain, weighted by the shared cost model.

Nodes are map samples (optionally every ``stride``-th); edges go to the 8 or 16 nearest directions.
An edge u->v costs either the analytic energy (J) of driving it at nominal speed, or the scenario's paper
cost. Unsafe cells (slope over the limit, and every cell within ``clearance`` -- by default half the Husky's
width -- of an obstacle, so that a route never asks the robot's body to pass through a rock) lose all their
edges, and so do edges whose pitch or side-slope (roll) along the move exceeds the unsafe limits -- removal
depends on direction.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from quasinav.costs.constants import RobotConstants
from quasinav.costs.energy import EnergyModel
from quasinav.costs.scenario_costs import Transition
from quasinav.terrain.scenarios import Scenario

__all__ = ["CostGraph", "build_cost_graph", "edge_offsets", "with_margin", "OBJECTIVES", "SAFETY_LIMITS"]

OBJECTIVES = ("energy", "scenario")
ROBOT_HALF_WIDTH = RobotConstants().width / 2  # the clearance kept from obstacles
SAFETY_LIMITS = ("unsafe_slope_deg", "unsafe_pitch_deg", "unsafe_roll_deg")  # what a planner's margin tightens


def with_margin(scenario: Scenario, margin_deg: float) -> Scenario:
    """``scenario`` with its slope, pitch and roll limits ``margin_deg`` degrees tighter (the graph a planner
    keeping that margin searches; the episode's own safety rules are untouched).

    >>> from quasinav.terrain import plane_scenario
    >>> with_margin(plane_scenario(), 5.0).safety.unsafe_slope_deg
    20.0
    """
    lowest = min(getattr(scenario.safety, k) for k in SAFETY_LIMITS)
    if not 0 <= margin_deg < lowest:
        raise ValueError(f"margin_deg must be >= 0 and below every safety limit ({lowest} deg), got {margin_deg}")
    safety = dataclasses.replace(scenario.safety, **{k: getattr(scenario.safety, k) - margin_deg
                                                     for k in SAFETY_LIMITS})
    return dataclasses.replace(scenario, safety=safety)


def edge_offsets(connectivity: int) -> np.ndarray:
    """Integer (di, dj) offsets of an 8- or 16-connected grid.

    >>> len(edge_offsets(16)), edge_offsets(8).tolist()[:2]
    (16, [[-1, -1], [-1, 0]])
    """
    king = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
    knight = [(di, dj) for di in (-2, -1, 1, 2) for dj in (-2, -1, 1, 2) if abs(di) != abs(dj)]
    if connectivity == 8:
        return np.array(king)
    if connectivity == 16:
        return np.array(king + knight)
    raise ValueError(f"connectivity must be 8 or 16, got {connectivity}")


@dataclass(frozen=True)
class CostGraph:
    """Directed grid graph: ``matrix[u, v]`` is the non-negative cost of edge u->v (absent = no edge).

    ``xy`` holds each node's world position, ``shape`` the node grid and ``stride`` the subsampling;
    node ``u`` is sample ``(stride * (u // shape[1]), stride * (u % shape[1]))`` of the map.
    """

    matrix: sparse.csr_matrix
    xy: np.ndarray
    shape: tuple[int, int]
    stride: int
    safe: np.ndarray  # (n_nodes,) bool: node may be visited

    def node_of(self, x: float, y: float, terrain) -> int:
        """The node nearest to world point (x, y)."""
        i, j = terrain.cell_of(x, y)
        a, b = int(round(i / self.stride)), int(round(j / self.stride))
        return min(a, self.shape[0] - 1) * self.shape[1] + min(b, self.shape[1] - 1)


def _edge_transitions(scenario: Scenario, stride: int, offsets: np.ndarray, clearance: float):
    """Per-edge arrays (source, target, transition, keep) for every in-map offset edge."""
    t = scenario.terrain
    idx = np.arange(0, t.shape[0], stride), np.arange(0, t.shape[1], stride)
    h = t.heights[np.ix_(*idx)].astype(np.float64)
    safe = ((t.slope <= scenario.safety.unsafe_slope) & ~t.obstacle_clearance_mask(clearance))[np.ix_(*idx)]
    crr = t.rolling_resistance[np.ix_(*idx)].astype(np.float64)
    v_soil = t.nominal_speed[np.ix_(*idx)].astype(np.float64)
    grain = None if scenario.grain is None else scenario.grain[np.ix_(*idx)].astype(np.float64)
    n0, n1 = h.shape
    ii, jj = np.meshgrid(np.arange(n0), np.arange(n1), indexing="ij")
    res = t.resolution * stride
    tan_pitch = math.tan(math.radians(scenario.safety.unsafe_pitch_deg))
    tan_roll = math.tan(math.radians(scenario.safety.unsafe_roll_deg))
    grad = t.gradient[np.ix_(*idx)].astype(np.float64)
    sources, targets, parts = [], [], []
    for di, dj in offsets:
        ti, tj = ii + di, jj + dj
        inside = (ti >= 0) & (ti < n0) & (tj >= 0) & (tj < n1)
        a_i, a_j, b_i, b_j = ii[inside], jj[inside], ti[inside], tj[inside]
        keep = safe[a_i, a_j] & safe[b_i, b_j]
        if abs(di) + abs(dj) == 3:  # knight move: it also crosses the two cells beside its midpoint
            keep &= safe[a_i + np.sign(di) * (abs(di) == 2), a_j + np.sign(dj) * (abs(dj) == 2)]
            keep &= safe[a_i + np.sign(di) * (abs(di) >= 1), a_j + np.sign(dj) * (abs(dj) >= 1)]
        dd = res * math.hypot(di, dj)
        dz = h[b_i, b_j] - h[a_i, a_j]
        ux, uy = di / math.hypot(di, dj), dj / math.hypot(di, dj)
        g = 0.5 * (grad[a_i, a_j] + grad[b_i, b_j])
        side = np.abs(-uy * g[:, 0] + ux * g[:, 1])  # side-slope across the move
        keep &= (np.abs(dz) / dd <= tan_pitch) & (side <= tan_roll)
        heading = math.atan2(dj, di)
        mid_grain = None if grain is None else np.arctan2(
            np.sin(grain[a_i, a_j]) + np.sin(grain[b_i, b_j]), np.cos(grain[a_i, a_j]) + np.cos(grain[b_i, b_j])
        )
        parts.append(
            dict(
                dd=np.full(dz.shape, dd),
                dz=dz,
                crr=0.5 * (crr[a_i, a_j] + crr[b_i, b_j]),
                v_soil=0.5 * (v_soil[a_i, a_j] + v_soil[b_i, b_j]),
                heading=np.full(dz.shape, heading),
                phi=np.zeros(dz.shape) if mid_grain is None else mid_grain,
                keep=keep,
            )
        )
        sources.append(a_i * n1 + a_j)
        targets.append(b_i * n1 + b_j)
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    keep = cat.pop("keep")
    src, dst = np.concatenate(sources)[keep], np.concatenate(targets)[keep]
    tr = Transition(**{k: v[keep] for k, v in cat.items()})
    xy = np.stack(t.xy_of(ii.ravel() * stride, jj.ravel() * stride), axis=-1)
    return src, dst, tr, (n0, n1), xy, safe.ravel(), grain is not None


def edge_energy(scenario: Scenario, tr: Transition, directional: bool, model: EnergyModel | None = None):
    """Energy (J) of each edge; on directional terrain the rolling resistance carries f_direction."""
    model = model or EnergyModel()
    crr = tr.crr * scenario.costs.direction_factor(tr.heading, tr.phi) if directional else tr.crr
    return model.segment_energy(tr.dd, tr.dz, crr)


def build_cost_graph(
    scenario: Scenario, objective: str = "energy", connectivity: int = 16, stride: int = 1,
    clearance: float = ROBOT_HALF_WIDTH,
) -> CostGraph:
    """Build the directed cost graph of ``scenario``.

    ``objective="energy"`` weights edges by the analytic energy in J (the oracle's default);
    ``"scenario"`` by the scenario's paper cost (C_energy, C_hill or C_terrain * f_direction).
    ``clearance`` (m) drops the cells that close to an obstacle (0: only the obstacle itself).
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if not (isinstance(stride, int) and stride >= 1):
        raise ValueError(f"stride must be a positive integer, got {stride!r}")
    src, dst, tr, shape, xy, safe, directional = _edge_transitions(scenario, stride, edge_offsets(connectivity),
                                                                    clearance)
    if objective == "energy":
        weight = edge_energy(scenario, tr, directional)
    else:
        weight = scenario.costs.cost(scenario.name, tr)
    # csgraph treats explicit zeros as missing edges: keep zero-cost edges with a tiny positive weight
    weight = np.maximum(weight, 1e-9)
    n = shape[0] * shape[1]
    matrix = sparse.csr_matrix((weight, (src, dst)), shape=(n, n))
    return CostGraph(matrix, xy, shape, stride, safe)
