"""Proposition 1 as a planner: A* over a graph of poses with a learned quasimetric heuristic.

With a quasimetric ``d`` and observed edge costs ``c``, the calibrated heuristic
``h(n) = d(n, g) / kappa`` with ``kappa = max_edges d / c`` satisfies ``h(n) <= c(n, m) + h(m)``
on every edge (``d(n, g) <= d(n, m) + d(m, g)`` and ``d(n, m) / kappa <= c(n, m)``): it is
consistent and admissible, so A* returns the optimal path of the cost graph while expanding
fewer nodes than Dijkstra when ``d`` is informative. ``mode="learned"`` instead searches the
same edges weighted by the learned ``d`` itself (for graphs without a cost model; its plans
are only as good as ``d``).
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
import torch
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torch import nn

from quasinav.quasimetrics import QuasimetricHead

# Relative margin on the calibration factor: absorbs float32 rounding of d.
_CALIBRATION_MARGIN = 1e-5


@dataclass(frozen=True)
class SearchResult:
    """A search outcome: node ``path`` (start to goal, empty if unreachable), its ``cost``
    under the searched edge weights and the number of ``expanded`` nodes."""

    path: list[int]
    cost: float
    expanded: int


def _checked_costs(costs: sp.spmatrix) -> sp.csr_matrix:
    costs = sp.csr_matrix(costs)
    if costs.shape[0] != costs.shape[1]:
        raise ValueError(f"the cost graph must be square, got shape {costs.shape}")
    if costs.nnz and (not np.isfinite(costs.data).all() or costs.data.min() < 0):
        raise ValueError(f"edge costs must be finite and non-negative, got min {costs.data.min()}")
    return costs


def astar(
    costs: sp.spmatrix, source: int, goal: int, heuristic: np.ndarray | None = None
) -> SearchResult:
    """A* from ``source`` to ``goal`` on a directed CSR cost graph; Dijkstra if no heuristic.

    Closed nodes are reopened when a cheaper path reaches them, so the result is optimal for
    any admissible heuristic (consistent ones never reopen). Ties in ``f`` prefer larger
    ``g`` (deeper nodes).

    Examples:
        >>> graph = sp.csr_matrix(np.array([[0, 1, 4], [0, 0, 1], [0, 0, 0]], dtype=float))
        >>> astar(graph, 0, 2)
        SearchResult(path=[0, 1, 2], cost=2.0, expanded=3)
        >>> astar(graph, 0, 2, heuristic=np.array([2.0, 1.0, 0.0])).expanded
        3
    """
    costs = _checked_costs(costs)
    n = costs.shape[0]
    if not (0 <= source < n and 0 <= goal < n):
        raise ValueError(f"source {source} and goal {goal} must be nodes in [0, {n})")
    h = np.zeros(n) if heuristic is None else np.asarray(heuristic, dtype=np.float64)
    if h.shape != (n,):
        raise ValueError(f"heuristic must have shape ({n},), got {h.shape}")
    g = np.full(n, np.inf)
    parent = np.full(n, -1)
    g[source] = 0.0
    tie = itertools.count()
    frontier = [(h[source], -0.0, next(tie), source)]
    closed = np.zeros(n, dtype=bool)
    expanded = 0
    indptr, indices, data = costs.indptr, costs.indices, costs.data
    while frontier:
        _, neg_g, _, node = heapq.heappop(frontier)
        if closed[node] or -neg_g > g[node]:
            continue  # stale entry
        closed[node] = True
        expanded += 1
        if node == goal:
            break
        for k in range(indptr[node], indptr[node + 1]):
            nbr, new_g = indices[k], g[node] + data[k]
            if new_g < g[nbr]:
                g[nbr], parent[nbr], closed[nbr] = new_g, node, False
                heapq.heappush(frontier, (new_g + h[nbr], -new_g, next(tie), nbr))
    if not np.isfinite(g[goal]):
        return SearchResult([], float("inf"), expanded)
    path = [goal]
    while path[-1] != source:
        path.append(int(parent[path[-1]]))
    return SearchResult(path[::-1], float(g[goal]), expanded)


def calibration_factor(d_edges: np.ndarray, c_edges: np.ndarray) -> float:
    """``kappa = max d / c`` over edges (times ``1 + 1e-5``); ``d / kappa <= c`` on all edges.

    Edges with ``c = 0`` must have ``d = 0`` (otherwise no finite ``kappa`` exists).

    Examples:
        >>> calibration_factor(np.array([1.0, 3.0]), np.array([2.0, 2.0]))  # doctest: +ELLIPSIS
        1.50001...
    """
    d_edges, c_edges = np.asarray(d_edges, np.float64), np.asarray(c_edges, np.float64)
    if d_edges.shape != c_edges.shape:
        raise ValueError(f"d_edges {d_edges.shape} and c_edges {c_edges.shape} differ in shape")
    if (c_edges < 0).any() or (d_edges < 0).any():
        raise ValueError(f"distances and costs must be non-negative, got min cost {c_edges.min()}")
    zero = c_edges == 0
    if (d_edges[zero] > 0).any():
        raise ValueError("an edge with zero cost has a positive learned distance: no calibration exists")
    ratios = d_edges[~zero] / c_edges[~zero]
    kappa = float(ratios.max()) if ratios.size else 0.0
    return (kappa if kappa > 0 else 1.0) * (1.0 + _CALIBRATION_MARGIN)


class QuasimetricAStar(nn.Module):
    """Plan on a graph of nodes (lattice poses or replay states) with a learned quasimetric.

    ``forward(observation, goal)`` snaps each observation and goal to its nearest node
    (Euclidean in observation space), plans, and returns the observation of the node
    ``lookahead`` steps along the path (the goal node when closer) as the subgoal.

    Args:
        encoder: maps observations ``(..., obs_dim)`` to embeddings (e.g.
            ``StateActionEmbedding.state_encoder``).
        head: the quasimetric head.
        node_observations: ``(N, obs_dim)`` observations of the nodes.
        costs: ``(N, N)`` sparse directed edge costs (the graph's edges).

    Keyword Args:
        mode: ``"astar"`` (real edge costs, calibrated learned heuristic) or ``"learned"``
            (Dijkstra on the edges weighted by the learned ``d``).
        lookahead: path steps to the subgoal (>= 1).

    Call :meth:`refresh` after the encoder or head change (embeddings are cached).
    """

    def __init__(
        self,
        encoder: nn.Module,
        head: QuasimetricHead,
        node_observations: torch.Tensor,
        costs: sp.spmatrix,
        *,
        mode: Literal["astar", "learned"] = "astar",
        lookahead: int = 1,
    ) -> None:
        super().__init__()
        if mode not in ("astar", "learned"):
            raise ValueError(f"mode must be 'astar' or 'learned', got {mode!r}")
        if lookahead < 1:
            raise ValueError(f"lookahead must be at least 1, got {lookahead!r}")
        self.costs = _checked_costs(costs)
        if node_observations.ndim != 2 or node_observations.shape[0] != self.costs.shape[0]:
            raise ValueError(
                f"node_observations must be ({self.costs.shape[0]}, obs_dim) to match the "
                f"graph, got {tuple(node_observations.shape)}"
            )
        self.encoder, self.head = encoder, head
        self.mode, self.lookahead = mode, int(lookahead)
        self.register_buffer("node_observations", node_observations)
        self.refresh()

    @torch.no_grad()
    def refresh(self) -> None:
        """Recompute node embeddings, the calibration factor and the learned edge weights."""
        self._z = self.encoder(self.node_observations)
        coo = self.costs.tocoo()
        src, dst = torch.as_tensor(coo.row, dtype=torch.long), torch.as_tensor(coo.col, dtype=torch.long)
        d_edges = self.head(self._z[src], self._z[dst]).double().numpy()
        self.kappa = calibration_factor(d_edges, coo.data)
        # CSR drops explicit zeros: keep zero-distance edges with a negligible weight
        weights = np.maximum(d_edges, 1e-12)
        self.learned_costs = sp.csr_matrix((weights, (coo.row, coo.col)), shape=self.costs.shape)

    @torch.no_grad()
    def heuristic(self, goal: int) -> np.ndarray:
        """Calibrated ``h(n) = d(n, goal) / kappa`` for every node."""
        d = self.head(self._z, self._z[goal].expand_as(self._z)).double().numpy()
        return d / self.kappa

    def plan(self, source: int, goal: int) -> SearchResult:
        """Search between node indices with the configured mode."""
        if self.mode == "astar":
            return astar(self.costs, source, goal, self.heuristic(goal))
        return astar(self.learned_costs, source, goal)

    def nearest_node(self, observation: torch.Tensor) -> torch.Tensor:
        """Index of the node closest to each observation ``(B, obs_dim)``."""
        return torch.cdist(observation.to(self.node_observations), self.node_observations).argmin(-1)

    def forward(self, observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        batch = observation.shape[:-1]
        obs, goal = observation.reshape(-1, observation.shape[-1]), goal.reshape(-1, goal.shape[-1])
        subgoals = []
        for s, g in zip(self.nearest_node(obs).tolist(), self.nearest_node(goal).tolist()):
            path = self.plan(s, g).path or [s]
            subgoals.append(path[min(self.lookahead, len(path) - 1)])
        return self.node_observations[torch.as_tensor(subgoals, dtype=torch.long)].reshape(*batch, -1)


class QuasimetricPlanner(TensorDictModule):
    """:class:`QuasimetricAStar` as a ``TensorDictModule`` writing a ``subgoal`` key.

    Examples:
        >>> from quasinav.quasimetrics import AsymmetricNormHead
        >>> from tensordict import TensorDict
        >>> xy = torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
        >>> costs = sp.csr_matrix(np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=float))
        >>> planner = QuasimetricPlanner(nn.Identity(), AsymmetricNormHead(2), xy, costs)
        >>> td = TensorDict({"observation": xy[:1], "goal": xy[2:]}, batch_size=[1])
        >>> planner(td)["subgoal"]
        tensor([[1., 0.]])
    """

    def __init__(
        self,
        encoder: nn.Module,
        head: QuasimetricHead,
        node_observations: torch.Tensor,
        costs: sp.spmatrix,
        *,
        mode: Literal["astar", "learned"] = "astar",
        lookahead: int = 1,
        in_keys: Sequence[NestedKey] = ("observation", "goal"),
        out_keys: Sequence[NestedKey] = ("subgoal",),
    ) -> None:
        search = QuasimetricAStar(
            encoder, head, node_observations, costs, mode=mode, lookahead=lookahead
        )
        super().__init__(search, in_keys=list(in_keys), out_keys=list(out_keys))
