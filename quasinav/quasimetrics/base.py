"""The common quasimetric head interface."""

from __future__ import annotations

import torch
from torch import nn


class QuasimetricHead(nn.Module):
    """Base class of every quasimetric head.

    A head maps two embedding tensors ``x`` and ``y`` of shape ``(..., dim)`` (broadcastable
    against each other) to distances ``d(x, y)`` of the broadcast batch shape ``(...)``.
    ``pairwise(x, y)`` gives the ``(B, B')`` table ``d(x_i, y_j)``, ``edges(z, src, dst)`` the distances
    along a graph's edges from its nodes' embeddings, ``from_nodes(z, src, y)`` those from its nodes to one
    target per edge.

    Subclasses implement :meth:`_distance` on already broadcast inputs and set the flags
    ``guaranteed_quasimetric`` (d >= 0, d(x, x) = 0 and the triangle inequality hold for
    every parameter value) and ``positively_homogeneous`` (d(cx, cy) = c d(x, y) for c > 0).

    Args:
        dim: size of the embeddings the head reads.
    """

    guaranteed_quasimetric: bool = False
    positively_homogeneous: bool = False

    def __init__(self, dim: int) -> None:
        super().__init__()
        if int(dim) != dim or dim < 1:
            raise ValueError(f"dim must be a positive integer, got {dim!r}")
        self.dim = int(dim)

    def _check(self, t: torch.Tensor, name: str) -> None:
        if t.ndim == 0 or t.shape[-1] != self.dim:
            raise ValueError(
                f"{type(self).__name__} expects {name} of shape (..., {self.dim}), "
                f"got {tuple(t.shape)}"
            )

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Distances ``d(x, y)`` of shape ``broadcast(x, y).shape[:-1]``."""
        self._check(x, "x")
        self._check(y, "y")
        x, y = torch.broadcast_tensors(x, y)
        return self._distance(x, y)

    def pairwise(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """All-pairs table ``D[..., i, j] = d(x[..., i, :], y[..., j, :])``."""
        self._check(x, "x")
        self._check(y, "y")
        if x.ndim < 2 or y.ndim < 2:
            raise ValueError(
                f"pairwise expects (..., B, {self.dim}) inputs, got {tuple(x.shape)} "
                f"and {tuple(y.shape)}"
            )
        return self._pairwise(x, y)

    def edges(self, z: torch.Tensor, src: torch.Tensor, dst: torch.Tensor) -> torch.Tensor:
        """Distances ``d(z[src[e]], z[dst[e]])`` along a graph's edges ``e``, from the nodes' embeddings
        ``z`` of shape ``(nodes, dim)``; a head may share per-node work between a node's edges."""
        self._check(z, "z")
        if z.ndim != 2 or src.shape != dst.shape or src.ndim != 1:
            raise ValueError(f"edges expects z of shape (nodes, {self.dim}) and 1-D src, dst of one length, "
                             f"got {tuple(z.shape)}, {tuple(src.shape)}, {tuple(dst.shape)}")
        return self._from_nodes(z, src, z[dst])

    def from_nodes(self, z: torch.Tensor, src: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Distances ``d(z[src[e]], y[e])`` from graph nodes (embeddings ``z`` of shape ``(nodes, dim)``) to one
        target ``y[e]`` per edge (``y`` of shape ``(edges, dim)``); a head may share per-node work between a
        node's edges. :meth:`edges` is the case ``y = z[dst]``.

        Example:
            >>> from quasinav.quasimetrics import IQEHead
            >>> head, z, y = IQEHead(4, components=2), torch.randn(3, 4), torch.randn(5, 4)
            >>> src = torch.tensor([0, 0, 2, 1, 2])
            >>> torch.equal(head.from_nodes(z, src, y), head(z[src], y))
            True
        """
        self._check(z, "z")
        self._check(y, "y")
        if z.ndim != 2 or y.ndim != 2 or src.shape != y.shape[:1]:
            raise ValueError(f"from_nodes expects z of shape (nodes, {self.dim}), y of shape (edges, {self.dim}) "
                             f"and 1-D src of y's length, got {tuple(z.shape)}, {tuple(y.shape)}, {tuple(src.shape)}")
        return self._from_nodes(z, src, y)

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def _from_nodes(self, z: torch.Tensor, src: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self._distance(z[src], y)

    def _pairwise(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self(x.unsqueeze(-2), y.unsqueeze(-3))

    def extra_repr(self) -> str:
        return f"dim={self.dim}"
