"""The uniformly random policy: (v, omega) drawn uniformly within the action bounds at every step, whatever it
observes. The floor every learner must beat (``algo=random``); nothing learns, and ``quasinav-train`` goes
straight to the held-out evaluation, on the same episodes as every other method. Its draws come from torch's
generator, which the evaluation seeds per episode from ``eval.seed``: every training seed gives the same
held-out episodes, so it is one policy, run with one seed.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import FixedPolicy

__all__ = ["UniformActor", "RandomPolicyUpdate"]


class UniformActor(TensorDictModuleBase):
    """Writes ``action`` ~ U(low, high) for every batch element (torch's global generator: seeded runs repeat).

    Example:
        >>> from tensordict import TensorDict
        >>> actor = UniformActor("x", torch.tensor([0.0, -1.0]), torch.tensor([1.0, 1.0]))
        >>> a = actor(TensorDict({"x": torch.zeros(5, 3)}, [5]))["action"]
        >>> a.shape, bool((a[:, 0] >= 0).all() and (a.abs() <= 1).all())
        (torch.Size([5, 2]), True)
    """

    def __init__(self, in_key: str, low: torch.Tensor, high: torch.Tensor):
        super().__init__()
        self.in_keys, self.out_keys = [in_key], ["action"]
        self.register_buffer("low", low.float())
        self.register_buffer("span", high.float() - low.float())

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        u = torch.rand(*tensordict.batch_size, self.low.shape[-1], device=self.low.device)
        tensordict.set("action", self.low + self.span * u)
        return tensordict


@register_algorithm("random")
class RandomPolicyUpdate(FixedPolicy):
    """No update: the policy is :class:`UniformActor`."""

    @classmethod
    def make_actor(cls, in_key, in_dim, low, high, algo, prior_key):
        return UniformActor(in_key, low, high)

    @classmethod
    def deployment_actor(cls, actor, low, high):
        return actor  # random whatever the exploration type
