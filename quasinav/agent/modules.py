"""Lean TensorDict modules for the acting path: what runs at every step of collection and on the robot.

tensordict's generic modules pay per-call bookkeeping that dominates a batch-1 policy call (measured: 0.14 ms of
``TensorDict.from_any`` per ``TensorDictModule`` call, 0.7 ms of key bookkeeping per ``TensorDictSequential``
call). These do the same work without it:

* :class:`LeanModule` -- ``out_keys = module(*in_keys)``;
* :class:`Chain` -- modules in order on one TensorDict;
* :class:`Concat` -- concatenate keys into one;
* :class:`DeterministicAction` -- the Tanh-Normal actor's deterministic action without the distribution.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> td = TensorDict({"a": torch.ones(2, 1), "b": torch.zeros(2, 2)}, [2])
    >>> Chain(Concat(["a", "b"], "ab"), LeanModule(torch.nn.Linear(3, 1), ["ab"], ["y"]))(td)["y"].shape
    torch.Size([2, 1])
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.modules import ProbabilisticActor

__all__ = ["LeanModule", "Chain", "Concat", "DeterministicAction"]


class LeanModule(TensorDictModuleBase):
    """``out_keys = module(*in_keys)`` on a TensorDict: a TensorDictModule without its per-call overhead.

    tensordict 0.14's ``TensorDictModule`` passes every output through ``TensorDict.from_any``, which asks
    ``importlib`` whether pandas is installed on each call: 0.14 ms of a 0.15 ms call at batch 1 (measured),
    the largest single cost of acting at batch 1.
    """

    def __init__(self, module: nn.Module, in_keys: list[str], out_keys: list[str]):
        super().__init__()
        self.module, self.in_keys, self.out_keys = module, list(in_keys), list(out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        outputs = self.module(*(tensordict.get(k) for k in self.in_keys))
        for key, value in zip(self.out_keys, outputs if isinstance(outputs, tuple) else (outputs,), strict=True):
            tensordict.set(key, value)
        return tensordict


class Chain(TensorDictModuleBase):
    """Run TensorDict modules in order on one TensorDict (``TensorDictSequential`` without its key
    bookkeeping, which costs about 0.7 ms per call at batch 1)."""

    def __init__(self, *modules: TensorDictModuleBase):
        super().__init__()
        self.steps = nn.ModuleList(modules)
        self.in_keys = list(dict.fromkeys(k for m in modules for k in m.in_keys))
        self.out_keys = list(dict.fromkeys(k for m in modules for k in m.out_keys))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        for module in self.steps:
            tensordict = module(tensordict)
        return tensordict


class DeterministicAction(TensorDictModuleBase):
    """The Tanh-Normal actor's deterministic action ``low + (high - low) (tanh(loc) + 1) / 2`` written to
    ``action``, without building the distribution: the deployment path (same action as
    :func:`make_actor`'s actor under ``ExplorationType.DETERMINISTIC``)."""

    def __init__(self, actor: ProbabilisticActor, low: torch.Tensor, high: torch.Tensor):
        super().__init__()
        self.params = actor.module[0]  # the LeanModule computing loc and scale
        self.in_keys, self.out_keys = list(self.params.in_keys), ["action"]
        self.register_buffer("low", low.float())
        self.register_buffer("span", high.float() - low.float())

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        loc, _ = self.params.module(*(tensordict.get(k) for k in self.in_keys))
        tensordict.set("action", self.low + self.span * (torch.tanh(loc) + 1) / 2)
        return tensordict


class Concat(TensorDictModuleBase):
    """Concatenate ``in_keys`` along the last dim into ``out_key``."""

    def __init__(self, in_keys: list[str], out_key: str):
        super().__init__()
        self.in_keys, self.out_keys = list(in_keys), [out_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], torch.cat([tensordict.get(k) for k in self.in_keys], dim=-1))
        return tensordict
