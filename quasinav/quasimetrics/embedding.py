"""State and state-action embeddings for quasimetric heads."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from quasinav.quasimetrics.base import QuasimetricHead


def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        if i:
            layers.append(nn.ReLU())
        layers.append(nn.Linear(fan_in, fan_out))
    return nn.Sequential(*layers)


class StateActionEmbedding(nn.Module):
    """The paper's state-action embedding ``e(s, a)``, built on a state embedding ``psi(s)``.

    ``psi`` is an MLP on the observation; ``e(s, a) = T(psi(s), a) = psi(s) + MLP([psi(s), a])``
    is a residual latent dynamics model (last layer zero-initialised, so ``e(s, a) = psi(s)``
    at start), as in QRL. State-to-state distances are ``head(psi(s), psi(g))``; the
    :func:`latent_dynamics_loss` term ``d(e(s, a), psi(s'))`` ties the two together, which is
    what gives the state-action distances of the paper a state-level meaning.

    Args:
        observation_dim: size of the observation vector.
        action_dim: size of the action vector (one-hot for discrete actions).
        dim: embedding size (the head's ``dim``).

    Keyword Args:
        hidden: hidden layer sizes of both MLPs.

    Examples:
        >>> _ = torch.manual_seed(0)
        >>> embedding = StateActionEmbedding(3, 2, 8, hidden=(16,))
        >>> obs, act = torch.randn(5, 3), torch.randn(5, 2)
        >>> embedding(obs, act).shape, embedding.embed_state(obs).shape
        (torch.Size([5, 8]), torch.Size([5, 8]))
        >>> torch.equal(embedding(obs, act), embedding.embed_state(obs))  # zero-init T
        True
    """

    def __init__(
        self,
        observation_dim: int,
        action_dim: int,
        dim: int,
        *,
        hidden: Sequence[int] = (256, 256),
    ) -> None:
        super().__init__()
        self.dim = dim
        self.state_encoder = _mlp([observation_dim, *hidden, dim])
        self.dynamics = _mlp([dim + action_dim, *hidden, dim])
        nn.init.zeros_(self.dynamics[-1].weight)
        nn.init.zeros_(self.dynamics[-1].bias)

    def embed_state(self, observation: torch.Tensor) -> torch.Tensor:
        """The state embedding ``psi(s)``."""
        return self.state_encoder(observation)

    def transition(self, state_embedding: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The latent dynamics ``T(z, a) = z + MLP([z, a])``."""
        return state_embedding + self.dynamics(torch.cat([state_embedding, action], -1))

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The state-action embedding ``e(s, a) = T(psi(s), a)``."""
        return self.transition(self.embed_state(observation), action)


def latent_dynamics_loss(
    head: QuasimetricHead, predicted: torch.Tensor, target: torch.Tensor
) -> torch.Tensor:
    """QRL's latent dynamics term ``mean(d(z_hat, z')^2 + d(z', z_hat)^2) / 2``.

    Examples:
        >>> from quasinav.quasimetrics import AsymmetricNormHead
        >>> latent_dynamics_loss(AsymmetricNormHead(1), torch.ones(2, 1), torch.zeros(2, 1))
        tensor(0.2500, grad_fn=<DivBackward0>)
    """
    return (head(predicted, target).pow(2) + head(target, predicted).pow(2)).mean() / 2
