"""Sum of quasimetric heads on the same embedding."""

from __future__ import annotations

import torch
from torch import nn

from quasinav.quasimetrics.base import QuasimetricHead


class SumHead(QuasimetricHead):
    """``d(x, y) = sum_k d_k(x, y)`` over heads reading the same embedding.

    A sum of quasimetrics is a quasimetric, and of positively homogeneous heads is
    positively homogeneous; the flags are the conjunction of the parts' flags. The usual
    choice is ``SumHead(AsymmetricNormHead(dim), IQEHead(dim))``: d_H's cheap potential-type
    asymmetry plus IQE's non-conservative part.

    Args:
        *heads: at least one :class:`QuasimetricHead`, all with the same ``dim``.

    Examples:
        >>> from quasinav.quasimetrics import AsymmetricNormHead, IQEHead
        >>> head = SumHead(AsymmetricNormHead(4), IQEHead(4, components=2, reduction="sum"))
        >>> x, y = torch.zeros(4), torch.ones(4)
        >>> torch.stack([head(x, y), head(y, x)]).detach()
        tensor([4., 2.])
    """

    def __init__(self, *heads: QuasimetricHead) -> None:
        if not heads:
            raise ValueError("SumHead needs at least one head")
        dims = {head.dim for head in heads}
        if len(dims) != 1:
            raise ValueError(f"SumHead heads must share one dim, got dims {sorted(dims)}")
        super().__init__(dims.pop())
        self.heads = nn.ModuleList(heads)
        self.guaranteed_quasimetric = all(h.guaranteed_quasimetric for h in heads)
        self.positively_homogeneous = all(h.positively_homogeneous for h in heads)

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return sum(head(x, y) for head in self.heads)

    def _pairwise(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return sum(head.pairwise(x, y) for head in self.heads)
