"""Proposition 1 in the loop: plan on the terrain graph with the learned quasimetric as edge costs.

The paper's Proposition 1: if ``d`` recovers the optimal short-horizon values, the minimum-cost path in the
state graph ``G`` with edge weights ``d(s, s')`` is the optimal constrained route. Here ``G`` is the
16-connected grid of each map at ``stride`` (the structure of :func:`~quasinav.planning.build_cost_graph`,
which drops unsafe cells and edges whose pitch or side-slope exceed the safety limits: the constraint
``C <= delta`` of the proposition, read from the elevation map), and its weights are

* ``"learned"`` -- ``d(n, m)`` of the online quasimetric between the nodes' ``qm_state`` (the method; the states
  come from :class:`~quasinav.transforms.quasimetric_state.QuasimetricState` with the quasimetric's ``inputs``,
  the function that gives the robot's own, so with ``inputs="terrain"`` an edge is priced by the terrain at its
  ends on any map), or
* ``"oracle"`` -- the analytic edge energy (a privileged reference), or
* ``"class_cost"`` -- the GANav-inspired class-cost map (:mod:`quasinav.planning.class_cost`: the map's true
  soil classes, priced by navigability level; a privileged baseline), or
* ``"distance"`` -- the edge length in metres (the shortest safe route: what the graph's safety structure
  gives without any cost model; the control for what the learned d adds).

Per episode (after each reset) :meth:`RouteGuidance.plan` runs Dijkstra from every env's goal on the reversed
graph. Each step :class:`RouteGuidance` then writes, from the robot's pose,

* ``route_vector`` (2): the body-frame (forward, left) offset to the route point ``lookahead`` metres ahead,
  divided by ``lookahead`` (so about unit length);
* ``route_cost`` (1): the route's cost-to-go ``D_G(s, g)`` (Proposition 1's value), in metres of average
  terrain (the weights are normalised to the graph's mean cost per metre).

Off the graph (an unsafe cell, or one cut off from the goal) the robot is steered to the nearest node that
reaches the goal, and its cost-to-go is that node's plus the gap in metres. The steering point is the nearest
node's, or with ``interpolate=True`` the bilinear blend of the four surrounding nodes' (it then moves
continuously with the robot); ``route_cost`` is always the nearest node's. With ``straighten > 0`` each node's
steering point moves on along its route, up to ``reach`` metres, as long as every route node it passes stays
within ``straighten`` metres of the straight line to it (string-pulling): the grid's zig-zag along a straight
stretch no longer swings the bearing, while bends larger than the tolerance stay.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from quasinav.terrain import make_scenario
    >>> sc = make_scenario("hill", seed=0)
    >>> guide = RouteGuidance([sc], mode="oracle")
    >>> guide.plan(torch.tensor([0]), torch.tensor([sc.goal], dtype=torch.float32))
    >>> td = guide(TensorDict({"pose": torch.tensor([[*sc.start, 0.0, 0.0]])}, [1]))
    >>> td["route_vector"].shape, bool(td["route_cost"] > 0)
    (torch.Size([1, 2]), True)
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy import ndimage
from scipy.sparse import csgraph, csr_matrix
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from quasinav.planning import build_cost_graph
from quasinav.planning.cost_graph import with_margin
from quasinav.planning.class_cost import class_edge_costs
from quasinav.transforms.quasimetric_state import QM_SCALE, QuasimetricState, local_frame

__all__ = ["RouteGuidance", "ROUTE_MODES"]

ROUTE_MODES = ("learned", "oracle", "class_cost", "distance")
_CHUNKS = 8  # local-frame edge weights are computed in this many pieces (bounded memory)


class _MapGraph:
    """The safe-edge structure of one map's cost graph, its nodes' ``qm_state``, its energy and class-cost
    weights."""

    def __init__(self, scenario, stride: int, state: QuasimetricState, map_id: int, margin_deg: float):
        graph = build_cost_graph(with_margin(scenario, margin_deg), "energy", stride=stride)
        coo = graph.matrix.tocoo()
        self.src, self.dst, self.energy = coo.row, coo.col, coo.data
        self.xy, self.shape, self.n = graph.xy, graph.shape, graph.xy.shape[0]
        z = scenario.terrain.height_at(self.xy[:, 0], self.xy[:, 1])
        self.states = state(torch.tensor(np.column_stack([self.xy, z])), torch.full((self.n,), map_id))
        self.lengths = np.linalg.norm(self.xy[self.dst] - self.xy[self.src], axis=-1)
        self.class_cost = class_edge_costs(scenario.terrain, self.xy, self.src, self.dst)
        self.entered = np.bincount(self.dst, minlength=self.n) > 0  # nodes some edge leads to

    def matrix(self, weights: np.ndarray) -> csr_matrix:
        # csgraph reads explicit zeros as missing edges: floor the weights
        return csr_matrix((np.maximum(weights, 1e-9), (self.src, self.dst)), shape=(self.n, self.n))

    def reversed_matrix(self, weights: np.ndarray) -> csr_matrix:
        """The graph with every edge reversed, for searches from the goal (cost-to-go)."""
        return self.matrix(weights).T.tocsr()


class RouteGuidance(TensorDictModuleBase):
    """Plans per-env routes to the goals and writes ``route_vector`` / ``route_cost`` from ``pose``.

    Args:
        scenarios: the maps (same shape, resolution and origin), indexed by the env's map id.
        mode: ``"learned"`` (edge weights from ``quasimetric``), ``"oracle"`` (energy), ``"class_cost"``
            (the class-cost map) or ``"distance"`` (metres).
        quasimetric: a :class:`~quasinav.agent.networks.QuasimetricModel` (``mode="learned"``).
        stride: map samples per graph node.
        lookahead: metres along the route to the steering point.
        margin_deg: the graph keeps slopes, pitches and side-slopes this many degrees inside the safety
            limits (a route on the limit is violated by any tracking error).
        interpolate: steer to the bilinear blend of the four surrounding nodes' steering points, which moves
            continuously with the robot, instead of the nearest node's, which jumps as the nearest node changes
            (each jump turns the robot, and turning costs skid-steer energy per radian).
        straighten: metres a route node may lie off the straight line from a node to its steering point; the
            point moves on along the route while that holds (0: the point stays ``lookahead`` metres ahead).
        reach: metres along the route the straightened steering point may move (default ``4 * lookahead``).
        state_scale: metres per ``qm_state`` position unit
            (:data:`~quasinav.transforms.quasimetric_state.QM_SCALE`).

    Costs are normalised per map to the graph's mean cost per metre, so ``route_cost`` reads in metres of
    average terrain whatever the mode (and whatever scale the learned d drifts to): shaping and baseline see
    the same scale in every mode, and only the relative costs of the moves differ.
    """

    in_keys = ["pose"]
    out_keys = ["route_vector", "route_cost"]

    def __init__(self, scenarios, mode: str = "learned", quasimetric=None, *, stride: int = 2,
                 lookahead: float = 2.0, margin_deg: float = 0.0, state_scale: float = QM_SCALE,
                 interpolate: bool = False, straighten: float = 0.0, reach: float | None = None):
        super().__init__()
        reach = 4 * lookahead if reach is None else reach
        if mode not in ROUTE_MODES:
            raise ValueError(f"route mode must be one of {ROUTE_MODES}, got {mode!r}")
        if mode == "learned" and quasimetric is None:
            raise ValueError("mode='learned' needs the quasimetric model")
        if not lookahead > 0:
            raise ValueError(f"lookahead must be > 0, got {lookahead}")
        if not straighten >= 0:
            raise ValueError(f"straighten must be >= 0 metres, got {straighten}")
        if straighten > 0 and not reach >= lookahead:
            raise ValueError(f"reach must be >= lookahead ({lookahead} m), got {reach}")
        self.mode, self.quasimetric, self.lookahead = mode, quasimetric, lookahead
        self.straighten, self.reach = straighten, reach
        self.stride, self.margin_deg, self.interpolate = stride, margin_deg, interpolate
        self.goal_radius = scenarios[0].goal_radius
        inputs = quasimetric.inputs if quasimetric is not None else "position"
        state = QuasimetricState(scenarios, inputs, state_scale)
        self.graphs = [_MapGraph(sc, stride, state, k, margin_deg) for k, sc in enumerate(scenarios)]
        t = scenarios[0].terrain
        self.origin, self.step = t.origin, t.resolution * stride
        self.grid = self.graphs[0].shape
        if interpolate and min(self.grid) < 2:
            raise ValueError(f"interpolate=True blends 2 x 2 nodes: the graph is only {self.grid} nodes")
        self.max_hops = math.ceil(lookahead / self.step)
        self.reach_hops = math.ceil(reach / self.step) if straighten > 0 else 0
        self.cost_to_go = self.targets = self.reached = None

    # ------------------------------------------------------------------ planning
    @torch.no_grad()
    def edge_weights(self, k: int) -> np.ndarray:
        """Edge weights of map ``k`` under the current mode, in metres of average terrain (see above)."""
        g = self.graphs[k]
        if self.mode == "oracle":
            raw = g.energy
        elif self.mode == "distance":
            raw = g.lengths
        elif self.mode == "class_cost":
            raw = g.class_cost
        elif self.quasimetric.frame == "world":
            z = self.quasimetric.embedding.embed_state(g.states)  # each node once
            raw = self.quasimetric.head.edges(z, torch.from_numpy(g.src), torch.from_numpy(g.dst)).double().numpy()
        else:  # each edge in its source's frame; a source in its own frame depends on the node alone
            embed, head = self.quasimetric.embedding.embed_state, self.quasimetric.head
            z_src = embed(local_frame(g.states, g.states))
            raw = []
            for a, b in zip(np.array_split(g.src, _CHUNKS), np.array_split(g.dst, _CHUNKS)):
                nodes, first = np.unique(a, return_inverse=True)  # the chunk's sources: their work is shared
                raw.append(head.from_nodes(z_src[nodes], torch.from_numpy(first),
                                           embed(local_frame(g.states[b], g.states[a]))))
            raw = torch.cat(raw).double().numpy()
        return raw * (g.lengths.sum() / max(raw.sum(), 1e-12))

    def _field(self, k: int, goal: tuple[float, float], reversed_graph: csr_matrix):
        """Cost-to-go (n,), steering points (n, 2) and reaches-the-goal mask (n,) of map ``k`` to ``goal``
        on ``reversed_graph`` (:meth:`_MapGraph.reversed_matrix` of the mode's edge weights).

        The search starts from every node within the goal radius that an edge leads to (the nearest such
        node if none is that close): a goal cell the tightened graph drops must not cut the goal off.
        Routes that end within the look-ahead aim at the goal itself.
        """
        g = self.graphs[k]
        gap = np.linalg.norm(g.xy - np.asarray(goal), axis=-1)
        if not g.entered.any():  # no edges at all: steer straight to the goal
            return np.zeros(g.n), np.broadcast_to(np.asarray(goal), (g.n, 2)).copy(), np.zeros(g.n, bool)
        sources = np.flatnonzero(g.entered & (gap <= self.goal_radius))
        if not sources.size:
            sources = [int(np.argmin(np.where(g.entered, gap, np.inf)))]
        dist, succ, _ = csgraph.dijkstra(reversed_graph, indices=sources, return_predecessors=True,
                                         min_only=True)
        ahead = self._steering_nodes(g.xy, succ)
        targets = np.where((succ[ahead] < 0)[:, None], np.asarray(goal), g.xy[ahead])
        reached = np.isfinite(dist)
        if not reached.all():
            _, (ii, jj) = ndimage.distance_transform_edt(~reached.reshape(self.grid), return_indices=True)
            nearest = (ii * self.grid[1] + jj).ravel()
            off = ~reached
            dist[off] = dist[nearest[off]] + np.linalg.norm(g.xy[off] - g.xy[nearest[off]], axis=-1)
            targets[off] = g.xy[nearest[off]]
        return dist, targets, reached

    def _steering_nodes(self, xy: np.ndarray, succ: np.ndarray) -> np.ndarray:
        """Each node's steering node on its route (``succ``: the next node, negative at the route's end): the first
        node at least ``lookahead`` metres of arc ahead; then, with ``straighten``, the next ones while every
        node passed stays within ``straighten`` metres of the straight line to it, up to ``reach`` metres."""
        n = xy.shape[0]
        ahead, arc, passed = np.arange(n), np.zeros(n), []
        for _ in range(self.max_hops):  # walk each node's route until `lookahead` metres of arc
            nxt = succ[ahead]
            move = (nxt >= 0) & (arc < self.lookahead)
            arc[move] += np.linalg.norm(xy[nxt[move]] - xy[ahead[move]], axis=-1)
            ahead = np.where(move, nxt, ahead)
            passed.append(ahead)
        if not self.reach_hops:  # no straightening
            return ahead
        going, passed = np.arange(n), np.stack(passed, 1)  # passed (n, hops): the route nodes each walk has passed
        for _ in range(self.reach_hops):  # string-pulling: move on while the chord keeps close to the route
            nxt = succ[ahead[going]]
            valid = nxt >= 0
            nxt = np.where(valid, nxt, ahead[going])
            step = np.linalg.norm(xy[nxt] - xy[ahead[going]], axis=-1)
            chord = (xy[nxt] - xy[going])[:, None]  # (going, 1, 2): from each node to its next candidate
            rel = xy[passed[going]] - xy[going][:, None]  # (going, hops, 2)
            t = np.clip((rel * chord).sum(-1) / np.maximum((chord**2).sum(-1), 1e-12), 0.0, 1.0)
            close = (np.linalg.norm(rel - t[..., None] * chord, axis=-1) <= self.straighten).all(-1)
            move = valid & (arc[going] + step <= self.reach + 1e-9) & close
            going = going[move]
            if not going.size:
                break
            arc[going] += step[move]
            ahead[going] = nxt[move]
            passed = np.concatenate([passed, ahead[:, None]], 1)
        return ahead

    def node_of(self, xy: torch.Tensor) -> torch.Tensor:
        """Flat index of the graph node nearest to world points ``(..., 2)``."""
        i = torch.round((xy[..., 0] - self.origin[0]) / self.step).long().clamp(0, self.grid[0] - 1)
        j = torch.round((xy[..., 1] - self.origin[1]) / self.step).long().clamp(0, self.grid[1] - 1)
        return i * self.grid[1] + j

    def _blended_targets(self, rows: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
        """Steering points ``(..., 2)`` at world points ``xy``: the bilinear blend of the four surrounding nodes'."""
        blended = torch.zeros_like(xy)
        corners, weights = [], []
        for axis in (0, 1):
            f = ((xy[..., axis] - self.origin[axis]) / self.step).clamp(0, self.grid[axis] - 1)
            low = f.floor().long().clamp(max=self.grid[axis] - 2)
            corners.append(low)
            weights.append(f - low)
        for di in (0, 1):
            for dj in (0, 1):
                w = (weights[0] if di else 1 - weights[0]) * (weights[1] if dj else 1 - weights[1])
                node = (corners[0] + di) * self.grid[1] + corners[1] + dj
                blended += w.unsqueeze(-1) * self.targets[rows, node]
        return blended

    def plan(self, map_ids: torch.Tensor, goals: torch.Tensor) -> None:
        """Plan every env's route: env ``i`` on map ``map_ids[i]`` to ``goals[i]`` (x, y)."""
        keys = [(k, tuple(goal)) for k, goal in zip(map_ids.tolist(), goals.cpu().double().tolist())]
        graphs, fields = {}, {}
        for k, goal in keys:
            if (k, goal) not in fields:
                if k not in graphs:
                    graphs[k] = self.graphs[k].reversed_matrix(self.edge_weights(k))
                fields[k, goal] = self._field(k, goal, graphs[k])
        chosen = [fields[key] for key in keys]
        self.cost_to_go = torch.tensor(np.stack([c for c, _, _ in chosen]), dtype=torch.float32)
        self.targets = torch.tensor(np.stack([t for _, t, _ in chosen]), dtype=torch.float32)
        self.reached = np.stack([r for _, _, r in chosen])

    # ------------------------------------------------------------------ per step
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.cost_to_go is None:
            raise RuntimeError("RouteGuidance.plan() must run after each reset, before the policy acts")
        pose = tensordict.get("pose")
        n = self.cost_to_go.shape[0]
        if pose.shape[0] != n:
            raise ValueError(f"planned for {n} envs, got a batch of {tuple(pose.shape[:-1])}")
        node = self.node_of(pose[..., :2])
        rows = torch.arange(n).view(n, *([1] * (node.dim() - 1))).expand_as(node)
        target = self._blended_targets(rows, pose[..., :2]) if self.interpolate else self.targets[rows, node]
        offset = target - pose[..., :2]
        c, s = torch.cos(pose[..., 3]), torch.sin(pose[..., 3])
        body = torch.stack([c * offset[..., 0] + s * offset[..., 1], -s * offset[..., 0] + c * offset[..., 1]], -1)
        tensordict.set("route_vector", body / self.lookahead)
        tensordict.set("route_cost", self.cost_to_go[rows, node].unsqueeze(-1))
        return tensordict
