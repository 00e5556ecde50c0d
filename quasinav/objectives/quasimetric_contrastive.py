"""The QuasiNav paper's contrastive quasimetric loss, exactly as written."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey

from quasinav.objectives.quasimetric_base import QuasimetricLossBase
from quasinav.quasimetrics import AsymmetricNormHead, QuasimetricHead, StateActionEmbedding

__all__ = ["QuasimetricContrastiveLoss"]


class QuasimetricContrastiveLoss(QuasimetricLossBase):
    r"""QuasiNav's contrastive loss on state-action embeddings (paper, "Quasimetric Embedding").

    ``L = R_t d(e(s, a), e(s', a'))^2 + R_t max(0, m - d(e(s, a), e(s'', a'')))``

    with ``(s, a) -> (s', a')`` consecutive pairs, ``(s'', a'')`` a random other sample of
    the batch and ``R_t`` the ``reduction`` (``"sum"`` as written in the paper, or
    ``"mean"``). Outputs ``loss_pos`` and ``loss_hinge`` (and ``loss_dynamics`` with
    ``dynamics_coeff > 0``); sum the ``loss_*`` keys.

    **What it learns.** The traversal cost never enters the loss, so it cannot learn cost.
    It learns the geometry of the transition graph of the data: consecutive pairs are pulled
    to 0 and random pairs pushed to at least ``m``, so by the triangle inequality a pair
    ``n`` data steps apart is spread at about ``m / n`` per step and pairs beyond ``m`` are
    left alone (no gradient): a margin-scaled, saturating step-count distance. Its
    asymmetry follows the direction in which the data were collected (only ``t -> t+1``
    pairs are pulled), not the cost asymmetry. With :class:`AsymmetricNormHead` the learned
    asymmetry is moreover a potential difference (zero circulation). Use
    :class:`~quasinav.objectives.QuasimetricCostLoss` to learn costs.

    State-level distances are ``head(psi(s), psi(g))``; ``dynamics_coeff > 0`` adds the
    latent dynamics term ``d(e(s, a), psi(s'))`` (both directions, squared) that makes
    ``psi`` consistent with ``e``.

    Args:
        embedding: a :class:`StateActionEmbedding` (``forward(obs, action)``,
            ``embed_state(obs)``).
        head: the quasimetric head (the paper: :class:`AsymmetricNormHead`).

    Keyword Args:
        margin: the hinge margin ``m`` (> 0).
        reduction: ``"sum"`` (as written) or ``"mean"``.
        negatives: ``"shift"`` (random other sample) or ``"roll"`` (next sample).
        dynamics_coeff: weight of the latent dynamics term (0 disables it).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from quasinav.objectives import QuasimetricContrastiveLoss
        >>> from quasinav.quasimetrics import AsymmetricNormHead, StateActionEmbedding
        >>> _ = torch.manual_seed(0)
        >>> data = TensorDict({
        ...     "observation": torch.randn(32, 3), "action": torch.randn(32, 2),
        ...     "next": {"observation": torch.randn(32, 3), "action": torch.randn(32, 2)},
        ... }, batch_size=[32])
        >>> buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(32), batch_size=8)
        >>> _ = buffer.extend(data)
        >>> loss = QuasimetricContrastiveLoss(
        ...     StateActionEmbedding(3, 2, 16, hidden=(32,)), AsymmetricNormHead(16), margin=2.0)
        >>> out = loss(buffer.sample())
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_hinge', 'loss_pos']
        >>> total = sum(v for k, v in out.items() if k.startswith("loss_"))
        >>> total.backward()
    """

    @dataclass
    class _AcceptedKeys:
        """Tensordict keys read by the loss.

        Attributes:
            observation: observation ``s``.
            action: action ``a``.
            next_observation: next observation ``s'``.
            next_action: the action ``a'`` taken at ``s'`` (e.g. shifted from a slice).
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        next_observation: NestedKey = ("next", "observation")
        next_action: NestedKey = ("next", "action")

    default_keys = _AcceptedKeys

    def __init__(
        self,
        embedding: StateActionEmbedding,
        head: QuasimetricHead,
        *,
        margin: float = 1.0,
        reduction: Literal["sum", "mean"] = "sum",
        negatives: Literal["shift", "roll"] = "shift",
        dynamics_coeff: float = 0.0,
    ) -> None:
        super().__init__(embedding, head, negatives=negatives, dynamics_coeff=dynamics_coeff, margin=margin)
        if reduction not in ("sum", "mean"):
            raise ValueError(f"reduction must be 'sum' or 'mean', got {reduction!r}")
        self.margin = float(margin)
        self.reduction = reduction

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        return [keys.observation, keys.action, keys.next_observation, keys.next_action]

    @property
    def out_keys(self) -> list[str]:
        keys = self.loss_keys("loss_pos", "loss_hinge")
        keys += ["dist_pos", "dist_neg", "hinge_active_fraction", "neg_asymmetry", "embedding_std"]
        if isinstance(self.head, AsymmetricNormHead):
            keys.append("w_saturated_fraction")
        return keys

    def _reduce(self, x: torch.Tensor) -> torch.Tensor:
        return x.sum() if self.reduction == "sum" else x.mean()

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        td = tensordict.reshape(-1)
        e = self.embedding(td[keys.observation], td[keys.action])
        e_next = self.embedding(td[keys.next_observation], td[keys.next_action])
        e_neg = e[self.random_pairs(e.shape[0], e.device)]
        d_pos = self.head(e, e_next)
        d_neg = self.head(e, e_neg)
        out = {
            "loss_pos": self._reduce(d_pos.pow(2)),
            "loss_hinge": self._reduce(torch.relu(self.margin - d_neg)),
        }
        if self.dynamics_coeff > 0:
            out["loss_dynamics"] = self.dynamics_loss(e, self.embedding.embed_state(td[keys.next_observation]))
        with torch.no_grad():
            out.update(
                dist_pos=d_pos.mean(),
                dist_neg=d_neg.mean(),
                hinge_active_fraction=(d_neg < self.margin).float().mean(),
                neg_asymmetry=(d_neg - self.head(e_neg, e)).abs().mean(),
                embedding_std=e.std(0).mean(),
            )
            if isinstance(self.head, AsymmetricNormHead):
                w = self.head.w
                out["w_saturated_fraction"] = ((w < 0.05) | (w > 0.95)).float().mean()
        return TensorDict(out, batch_size=[])
