"""The reward and cost critics' update: Adam on the summed value MSEs, ``epochs`` shuffled passes.

The minibatches hold only the critics' inputs and targets, and the critics' modules are called on their
tensors directly: the computation of :func:`~quasinav.safe.critics.critic_mse` on minibatches of the whole
batch, without gathering every key of the batch and wrapping every call (which took most of the update's time
at 256 envs: ``scripts/bench_train.py``).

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
from quasinav.safe.critics import explained_variance, value_mse

__all__ = ["CriticUpdate"]

_METRICS = (("critic/loss", "critic/explained_variance"), ("critic/cost_loss", "critic/cost_explained_variance"))


class CriticUpdate:
    """Fits ``critic`` to ``value_target`` and, when given, ``cost_critic`` to ``cost_value_target``, with one Adam
    over both (the losses are summed). Each critic is a one-output ``TensorDictModule``."""

    def __init__(self, critic, cost_critic=None, *, lr: float, epochs: int, minibatch_size: int):
        self.critic, self.cost_critic = critic, cost_critic
        self.epochs, self.minibatch_size = epochs, minibatch_size
        self.networks = [c for c in (critic, cost_critic) if c is not None]
        for network in self.networks:
            if len(network.out_keys) != 1:
                raise ValueError(f"a critic writes one value, this one writes {network.out_keys}")
        self.targets = ["value_target", "cost_value_target"][: len(self.networks)]
        # what the minibatches hold: the inputs the critics read and the targets
        self.input_keys = list(dict.fromkeys(k for network in self.networks for k in network.in_keys))
        # foreach: the same update as the per-tensor loop (bit for bit), in fewer calls
        self.optim = torch.optim.Adam([p for c in self.networks for p in c.parameters()], lr=lr, foreach=True)

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        columns = flat.select(*self.input_keys, *self.targets)
        for _ in range(self.epochs):
            for mb in minibatches(columns, self.minibatch_size):
                preds = [network.module(*(mb.get(k) for k in network.in_keys)) for network in self.networks]
                losses = [value_mse(pred, mb.get(target)) for pred, target in zip(preds, self.targets)]
                total = losses[0] if len(losses) == 1 else losses[0] + losses[1]
                self.optim.zero_grad()
                total.backward()
                self.optim.step()
        out = {}  # the last minibatch's loss and explained variance per critic
        for (loss_name, ev_name), pred, loss, target in zip(_METRICS, preds, losses, self.targets):
            out[loss_name] = loss.item()
            out[ev_name] = explained_variance(pred.detach(), mb.get(target).reshape(pred.shape)).item()
        return out

    def state_dict(self) -> dict:
        return {"networks": [c.state_dict() for c in self.networks], "optim": self.optim.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        for network, network_state in zip(self.networks, state["networks"], strict=True):
            network.load_state_dict(network_state)
        self.optim.load_state_dict(state["optim"])
