"""What the two quasimetric losses share: an embedding and a head, the random pairs, the latent dynamics term.

Example:
    >>> import torch
    >>> from quasinav.objectives.quasimetric_base import QuasimetricLossBase
    >>> from quasinav.quasimetrics import IQEHead, StateActionEmbedding
    >>> loss = QuasimetricLossBase(StateActionEmbedding(3, 2, 16, hidden=(32,)), IQEHead(16, components=4),
    ...                            negatives="roll", dynamics_coeff=0.5)
    >>> loss.loss_keys("loss_push")
    ['loss_push', 'loss_dynamics']
    >>> QuasimetricLossBase(loss.embedding, loss.head, negatives="roll", dynamics_coeff=0.0, margin=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: margin must be positive, got -1.0
"""

from __future__ import annotations

from typing import Literal

import torch
from torchrl.objectives import LossModule

from quasinav.quasimetrics import QuasimetricHead, StateActionEmbedding, latent_dynamics_loss, negative_indices

__all__ = ["QuasimetricLossBase"]


class QuasimetricLossBase(LossModule):
    """Base of :class:`~quasinav.objectives.QuasimetricCostLoss` and
    :class:`~quasinav.objectives.QuasimetricContrastiveLoss` (no value estimator).

    Args:
        embedding: a :class:`StateActionEmbedding` (``embed_state(obs)`` is ``psi``, ``transition(z, a)`` ``T``).
        head: the quasimetric head.

    Keyword Args:
        negatives: ``"shift"`` (a random other sample) or ``"roll"`` (the next sample) as random pairs.
        dynamics_coeff: weight of the latent dynamics term (>= 0; 0 disables it).
        **positive: the subclass's hyperparameters that must be > 0, by name (checked here).
    """

    def __init__(
        self,
        embedding: StateActionEmbedding,
        head: QuasimetricHead,
        *,
        negatives: Literal["shift", "roll"],
        dynamics_coeff: float,
        **positive: float,
    ) -> None:
        super().__init__()
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
        if dynamics_coeff < 0:
            raise ValueError(f"dynamics_coeff must be non-negative, got {dynamics_coeff!r}")
        if negatives not in ("shift", "roll"):
            raise ValueError(f"negatives must be 'shift' or 'roll', got {negatives!r}")
        self.embedding = embedding
        self.head = head
        self.negatives = negatives
        self.dynamics_coeff = float(dynamics_coeff)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator: nothing to forward."""

    def loss_keys(self, *keys: str) -> list[str]:
        """``keys``, then ``loss_dynamics`` when the dynamics term is on."""
        return [*keys, "loss_dynamics"] if self.dynamics_coeff > 0 else list(keys)

    def random_pairs(self, batch: int, device: torch.device) -> torch.Tensor:
        """For each of ``batch`` samples the index of another one (see :func:`negative_indices`)."""
        return negative_indices(batch, self.negatives, device=device)

    def dynamics_loss(self, predicted: torch.Tensor, next_state: torch.Tensor) -> torch.Tensor:
        """``dynamics_coeff`` times QRL's latent dynamics term between ``T(psi(s), a)`` and ``psi(s')``."""
        return self.dynamics_coeff * latent_dynamics_loss(self.head, predicted, next_state)
