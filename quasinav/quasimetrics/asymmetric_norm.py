"""QuasiNav's asymmetric-norm head d_H."""

from __future__ import annotations

import torch
from torch import nn

from quasinav.quasimetrics.base import QuasimetricHead


class AsymmetricNormHead(QuasimetricHead):
    r"""The paper's asymmetric norm distance ``d_H(x, y) = ||x - y||_H``.

    ``||v||_H = w^T max(v, 0) + (1 - w)^T max(-v, 0)`` with ``w = sigmoid(raw_w)`` in
    ``(0, 1)^dim``, which makes ``d_H`` a quasi-pseudometric for every parameter value.
    It decomposes exactly as ``d_H(x, y) = 0.5 ||x - y||_1 + phi(x) - phi(y)`` with the
    potential ``phi(x) = 0.5 (2w - 1)^T x`` (:meth:`potential`): its asymmetry is a potential
    difference, so its circulation around every cycle is zero. :meth:`pairwise` uses this
    identity (half L1 ``cdist`` plus potentials), which is exact and much faster than the
    broadcast form.

    Args:
        dim: embedding size.

    Keyword Args:
        init_w: initial value of every ``w_i`` (0.5 gives the symmetric ``0.5 ||x - y||_1``).

    Examples:
        >>> head = AsymmetricNormHead(2, init_w=0.75)
        >>> x, y = torch.tensor([1.0, 0.0]), torch.tensor([0.0, 0.0])
        >>> head(x, y), head(y, x)
        (tensor(0.7500, grad_fn=<SumBackward1>), tensor(0.2500, grad_fn=<SumBackward1>))
        >>> head.pairwise(torch.zeros(3, 2), torch.ones(4, 2)).shape
        torch.Size([3, 4])
    """

    guaranteed_quasimetric = True
    positively_homogeneous = True

    def __init__(self, dim: int, *, init_w: float = 0.5) -> None:
        super().__init__(dim)
        if not 0.0 < init_w < 1.0:
            raise ValueError(f"init_w must lie in (0, 1), got {init_w!r}")
        self.raw_w = nn.Parameter(torch.full((self.dim,), float(torch.logit(torch.tensor(init_w)))))

    @property
    def w(self) -> torch.Tensor:
        """The per-coordinate weights ``w = sigmoid(raw_w)``."""
        return torch.sigmoid(self.raw_w)

    def potential(self, x: torch.Tensor) -> torch.Tensor:
        """The potential ``phi(x) = 0.5 (2w - 1)^T x`` of shape ``x.shape[:-1]``."""
        self._check(x, "x")
        return 0.5 * (x * (2.0 * self.w - 1.0)).sum(-1)

    def _distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        v = x - y
        w = self.w
        return (w * torch.relu(v) + (1.0 - w) * torch.relu(-v)).sum(-1)

    def _pairwise(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        # Exact fast path: 0.5 cdist_L1(x, y) + phi(x)[:, None] - phi(y)[None, :].
        table = 0.5 * torch.cdist(x, y, p=1.0)
        table = table + self.potential(x).unsqueeze(-1) - self.potential(y).unsqueeze(-2)
        # Rounding can leave -1e-7 where the exact value is 0.
        return table.clamp_min(0.0)
