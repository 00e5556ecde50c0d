"""Interval Quasimetric Embedding (IQE) head."""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from quasinav.quasimetrics.base import QuasimetricHead


# interval sets up to which interval_union_length, without gradients, takes the running max in one torch.cummax
# (about half the time at batch 1 on one CPU thread) instead of its column loop (faster from a few thousand sets on)
_CUMMAX_MAX_SETS = 1024


def interval_union_length(x: torch.Tensor, y: torch.Tensor, order: torch.Tensor | None = None) -> torch.Tensor:
    """Lebesgue length of ``union_j [x_j, max(x_j, y_j)]`` over the last dimension.

    Sweep over the intervals sorted by start: each adds ``relu(end_j - max(start_j, M_j))``
    where ``M_j`` is the largest end of the intervals before it. ``order`` is ``x``'s argsort along the last
    dimension, when the caller already has it (e.g. one sort per graph node for all its edges).

    Examples:
        >>> interval_union_length(torch.tensor([0.0, 2.0]), torch.tensor([1.0, 3.0]))
        tensor(2.)
        >>> interval_union_length(torch.tensor([0.0, 0.5]), torch.tensor([1.0, 3.0]))
        tensor(3.)
        >>> interval_union_length(torch.tensor([1.0, 2.0]), torch.tensor([0.0, 0.0]))
        tensor(0.)
    """
    if order is None:
        start, order = torch.sort(x, dim=-1)
    else:
        start = x.gather(-1, order)
    end = torch.maximum(x, y).gather(-1, order)
    if end[..., 0].numel() <= _CUMMAX_MAX_SETS and not end.requires_grad:  # one op (its gradient at ties differs)
        reach = torch.cummax(end[..., :-1], -1).values
        covered = torch.cat([start[..., :1], torch.maximum(start[..., 1:], reach)], -1)
    else:  # column by column: the same values (max is exact), faster on the CPU for many sets
        covered, reach = [start[..., 0]], end[..., 0]
        for j in range(1, end.shape[-1]):
            covered.append(torch.maximum(start[..., j], reach))
            reach = torch.maximum(reach, end[..., j])
        covered = torch.stack(covered, -1)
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

    def _components(self, t: torch.Tensor) -> torch.Tensor:
        return t.reshape(*t.shape[:-1], self.components, self.dim // self.components)

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self._reduce(interval_union_length(self._components(x), self._components(y)))

    def _from_nodes(self, z: torch.Tensor, src: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        order = torch.sort(self._components(z), dim=-1).indices  # each node once, not once per edge
        return self._reduce(interval_union_length(self._components(z[src]), self._components(y), order[src]))

    def _reduce(self, per_component: torch.Tensor) -> torch.Tensor:
        if self.reduction == "sum":
            return per_component.sum(-1)
        alpha = torch.sigmoid(self.raw_alpha)
        return alpha * per_component.amax(-1) + (1.0 - alpha) * per_component.mean(-1)

    def extra_repr(self) -> str:
        return f"dim={self.dim}, components={self.components}, reduction={self.reduction!r}"
