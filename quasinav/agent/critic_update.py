"""The reward and cost critics' update: Adam on the summed value MSEs, ``epochs`` shuffled passes.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from quasinav.agent.networks import make_critic
    >>> critic = make_critic("x", 3, 8, "state_value")
    >>> update = CriticUpdate(critic, None, lr=1e-2, epochs=2, minibatch_size=4)
    >>> flat = TensorDict({"x": torch.randn(6, 3), "value_target": torch.randn(6, 1)}, [6])
    >>> sorted(update.step(flat))
    ['critic/explained_variance', 'critic/loss']
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from quasinav.agent.batches import minibatches
from quasinav.safe.critics import critic_mse

__all__ = ["CriticUpdate"]


class CriticUpdate:
    """Fits ``critic`` to ``value_target`` and, when given, ``cost_critic`` to ``cost_value_target``, with one Adam
    over both (the losses are summed)."""

    def __init__(self, critic, cost_critic=None, *, lr: float, epochs: int, minibatch_size: int):
        self.critic, self.cost_critic = critic, cost_critic
        self.epochs, self.minibatch_size = epochs, minibatch_size
        self.networks = [c for c in (critic, cost_critic) if c is not None]
        self.optim = torch.optim.Adam([p for c in self.networks for p in c.parameters()], lr=lr)

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        for _ in range(self.epochs):
            for mb in minibatches(flat, self.minibatch_size):
                loss_v, ev = critic_mse(mb, self.critic, "state_value", "value_target")
                total = loss_v
                if self.cost_critic is not None:
                    loss_c, cost_ev = critic_mse(mb, self.cost_critic, "cost_value", "cost_value_target")
                    total = total + loss_c
                self.optim.zero_grad()
                total.backward()
                self.optim.step()
        out = {"critic/loss": loss_v.item(), "critic/explained_variance": ev.item()}
        if self.cost_critic is not None:
            out.update({"critic/cost_loss": loss_c.item(), "critic/cost_explained_variance": cost_ev.item()})
        return out

    def state_dict(self) -> dict:
        return {"networks": [c.state_dict() for c in self.networks], "optim": self.optim.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        for network, network_state in zip(self.networks, state["networks"], strict=True):
            network.load_state_dict(network_state)
        self.optim.load_state_dict(state["optim"])
