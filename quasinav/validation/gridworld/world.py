"""Directed-cost graphs on grids with exact all-pairs shortest-path costs D*."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra


@dataclass(frozen=True)
class GridWorld:
    """A directed graph of grid cells with non-negative edge costs.

    Attributes:
        name: label used in tables.
        xy: ``(N, 2)`` node positions (cells or metres).
        costs: ``(N, N)`` CSR matrix, ``costs[i, j]`` the cost of the move ``i -> j``
            (absent entries are impossible moves).

    Examples:
        >>> world = GridWorld.from_edges("line", np.array([[0, 0], [1, 0]]), [0, 1], [1, 0], [1.0, 3.0])
        >>> world.shortest_paths()
        array([[0., 1.],
               [3., 0.]])
    """

    name: str
    xy: np.ndarray
    costs: sp.csr_matrix = field(repr=False)

    @classmethod
    def from_edges(cls, name, xy, src, dst, cost) -> GridWorld:
        """Build from edge lists; raises on negative or non-finite costs."""
        xy = np.asarray(xy, dtype=np.float64)
        src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
        cost = np.asarray(cost, dtype=np.float64)
        if not (src.shape == dst.shape == cost.shape):
            raise ValueError(f"edge arrays differ in shape: {src.shape}, {dst.shape}, {cost.shape}")
        if not np.isfinite(cost).all() or (cost < 0).any():
            raise ValueError(f"edge costs must be finite and non-negative, got min {cost.min()}")
        n = len(xy)
        # explicit zeros would be dropped by CSR; the worlds here have strictly positive costs
        if (cost == 0).any():
            raise ValueError("GridWorld edge costs must be strictly positive")
        return cls(name, xy, sp.csr_matrix((cost, (src, dst)), shape=(n, n)))

    @property
    def num_states(self) -> int:
        return self.costs.shape[0]

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(src, dst, cost)`` arrays of all directed edges, in CSR order."""
        csr = self.costs
        src = np.repeat(np.arange(self.num_states), np.diff(csr.indptr))
        return src, csr.indices.astype(np.int64), csr.data

    def shortest_paths(self) -> np.ndarray:
        """Exact all-pairs shortest-path costs ``D*`` (``inf`` where unreachable)."""
        return self._shortest_paths.copy()

    @cached_property
    def _shortest_paths(self) -> np.ndarray:
        return dijkstra(self.costs, directed=True)

    def step_counts(self) -> np.ndarray:
        """All-pairs shortest-path lengths in number of moves."""
        return dijkstra(self.costs, directed=True, unweighted=True)
