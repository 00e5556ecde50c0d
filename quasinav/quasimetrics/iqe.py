"""Interval Quasimetric Embedding (IQE) head."""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from quasinav.quasimetrics.base import QuasimetricHead


def interval_union_length(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Lebesgue length of ``union_j [x_j, max(x_j, y_j)]`` over the last dimension.

    Sweep over the intervals sorted by start: each adds ``relu(end_j - max(start_j, M_j))``
    where ``M_j`` is the largest end of the intervals before it.

    Examples:
        >>> interval_union_length(torch.tensor([0.0, 2.0]), torch.tensor([1.0, 3.0]))
        tensor(2.)
        >>> interval_union_length(torch.tensor([0.0, 0.5]), torch.tensor([1.0, 3.0]))
        tensor(3.)
        >>> interval_union_length(torch.tensor([1.0, 2.0]), torch.tensor([0.0, 0.0]))
        tensor(0.)
    """
    start, order = torch.sort(x, dim=-1)
    end = torch.maximum(x, y).gather(-1, order)
    previous_end = torch.cummax(end, dim=-1).values[..., :-1]
    covered = torch.cat([start[..., :1], torch.maximum(start[..., 1:], previous_end)], -1)
    return torch.relu(end - covered).sum(-1)


class IQEHead(QuasimetricHead):
    r"""Interval Quasimetric Embedding head (Wang & Isola, 2022, arXiv:2211.15120).

    The embedding is split into ``components`` groups of ``dim // components`` coordinates;
    component ``i`` has length ``d_i(x, y) = Leb(union_j [x_ij, max(x_ij, y_ij)])`` and the
    components are reduced by ``"sum"`` or ``"maxmean"``
    (``alpha max_i d_i + (1 - alpha) mean_i d_i``, ``alpha = sigmoid(raw_alpha)``, initial
    ``sigmoid(-1)`` as in QRL). A guaranteed, positively homogeneous quasimetric that can
    represent non-conservative (non-zero circulation) asymmetry. Own implementation of the
    torchqmet head (which is not on PyPI).

    Args:
        dim: embedding size, a multiple of ``components``.

    Keyword Args:
        components: number of components.
        reduction: ``"maxmean"`` (default) or ``"sum"``.

    Examples:
        >>> head = IQEHead(4, components=2, reduction="sum")
        >>> x = torch.tensor([0.0, 1.0, 0.0, 0.0])
        >>> y = torch.tensor([2.0, 3.0, 0.0, 1.0])
        >>> head(x, y), head(y, x)
        (tensor(4.), tensor(0.))
    """

    guaranteed_quasimetric = True
    positively_homogeneous = True

    def __init__(
        self,
        dim: int,
        *,
        components: int = 8,
        reduction: Literal["maxmean", "sum"] = "maxmean",
    ) -> None:
        super().__init__(dim)
        if components < 1 or self.dim % components:
            raise ValueError(f"components={components!r} must divide dim={self.dim}")
        if reduction not in ("maxmean", "sum"):
            raise ValueError(f"reduction must be 'maxmean' or 'sum', got {reduction!r}")
        self.components = int(components)
        self.reduction = reduction
        if reduction == "maxmean":
            self.raw_alpha = nn.Parameter(torch.tensor(-1.0))

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        shape = (*x.shape[:-1], self.components, self.dim // self.components)
        per_component = interval_union_length(x.reshape(shape), y.reshape(shape))
        if self.reduction == "sum":
            return per_component.sum(-1)
        alpha = torch.sigmoid(self.raw_alpha)
        return alpha * per_component.amax(-1) + (1.0 - alpha) * per_component.mean(-1)

    def extra_repr(self) -> str:
        return f"dim={self.dim}, components={self.components}, reduction={self.reduction!r}"
