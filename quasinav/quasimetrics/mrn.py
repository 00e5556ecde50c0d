"""Metric Residual Network head, the fixed (p = 1) variant."""

from __future__ import annotations

import torch

from quasinav.quasimetrics.base import QuasimetricHead


class MRNHead(QuasimetricHead):
    r"""MRN-fixed head (Liu et al., AAAI 2023, arXiv:2208.08133; p = 1 fix of the IQE paper).

    The first ``dim // 2`` coordinates form a symmetric part, the rest an asymmetric part:
    ``d(x, y) = ||x_s - y_s||_2 / sqrt(dim_s) + max_j relu(x_a,j - y_a,j)``. With p = 1 the
    symmetric part is a metric, so the sum is a guaranteed quasimetric (the original
    p = 2, squared Euclidean, violates the triangle inequality). The residual's
    asymmetry is a "max" potential, so it is not limited to zero circulation.

    Args:
        dim: embedding size (at least 2).

    Examples:
        >>> head = MRNHead(2)
        >>> head(torch.tensor([0.0, 1.0]), torch.tensor([3.0, 0.0]))
        tensor(4.)
        >>> head(torch.tensor([3.0, 0.0]), torch.tensor([0.0, 1.0]))
        tensor(3.)
    """

    guaranteed_quasimetric = True
    positively_homogeneous = True

    def __init__(self, dim: int) -> None:
        super().__init__(dim)
        if self.dim < 2:
            raise ValueError(f"MRNHead needs dim >= 2, got {dim!r}")
        self.symmetric_dim = self.dim // 2

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        k = self.symmetric_dim
        symmetric = torch.linalg.vector_norm(x[..., :k] - y[..., :k], dim=-1) / k**0.5
        residual = torch.relu(x[..., k:] - y[..., k:]).amax(-1)
        return symmetric + residual
