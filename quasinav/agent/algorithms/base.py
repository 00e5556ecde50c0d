"""What every algorithm provides to the learner: an actor update built from its config node.

An :class:`ActorUpdate` owns the actor's loss (whose value estimator fills the advantages), its optimiser or
trust-region step, any constraint machinery (tightener, Lagrange multiplier) and their ``state_dict``. The
learner calls, once per iteration, :meth:`~ActorUpdate.estimate_advantages` on the whole ``[N, T]`` batch and
:meth:`~ActorUpdate.step` on its flattened real steps.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from tensordict import TensorDictBase
from torchrl.objectives import LossModule

__all__ = ["ActorUpdate"]


class ActorUpdate(ABC):
    """One algorithm's actor update. Subclasses set :attr:`constrained` (whether a cost critic is trained and a
    cost signal is needed) and implement :meth:`from_config` and :meth:`step`."""

    constrained: ClassVar[bool] = True

    def __init__(self, loss: LossModule):
        self.loss = loss

    @classmethod
    @abstractmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> ActorUpdate:
        """Build from the ``algo`` and ``tightening`` config nodes (each reads only its own keys)."""

    def set_keys(self, **keys) -> None:
        """Point the loss at batch keys (``reward``, ``cost``, ...), as ``LossModule.set_keys`` does."""
        self.loss.set_keys(**keys)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        """Fill the reward (and, if constrained, cost) advantages and value targets of ``batch`` in place."""
        self.loss.value_estimator(batch)

    @abstractmethod
    def step(self, flat: TensorDictBase) -> dict[str, float]:
        """Update the actor on the flat batch of one iteration; returns the metrics to log."""

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        if state:
            raise ValueError(f"{type(self).__name__} keeps no state, got keys {sorted(state)}")
