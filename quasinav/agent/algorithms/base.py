"""What every algorithm provides to the learner: an actor update built from its config node.

An :class:`ActorUpdate` owns the actor's loss (whose value estimator fills the advantages), its optimiser or
trust-region step, any constraint machinery (tightener, Lagrange multiplier) and their ``state_dict``. The
learner calls, once per iteration, :meth:`~ActorUpdate.write_reward` and
:meth:`~ActorUpdate.estimate_advantages` on the whole ``[N, T]`` batch and :meth:`~ActorUpdate.step` on its
flattened real steps.

What a baseline changes besides its update is declared here too, so the learner has no per-algorithm branch:

* :meth:`~ActorUpdate.make_actor` -- its policy network and distribution (default: the shared Tanh-Normal
  actor of :func:`~quasinav.agent.networks.make_actor`); an actor that reads a sensing patch names it in its
  ``in_keys`` and the learner keeps that patch in the batch;
* :meth:`~ActorUpdate.write_reward` -- its own reward terms, written to ``("next", "shaped_reward")``
  (:attr:`own_reward`), never over the env's ``reward``;
* :attr:`needs_quasimetric` -- whether its update reads the online quasimetric's ``qm_distance`` (so the
  learner builds and trains one even where the policy does not see it);
* :attr:`trains_critics` -- whether the learner's shared :class:`~quasinav.agent.critic_update.CriticUpdate`
  fits the value critics (off: an update without a state-value critic, or with its own);
* :attr:`learns` -- whether there is anything to update at all (off: a fixed controller, such as a planner
  followed by pure pursuit; the learner then skips collection's update and training does not change it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import torch
from tensordict import TensorDictBase
from torchrl.objectives import LossModule

from quasinav.agent.modules import DeterministicAction
from quasinav.agent.networks import make_actor

__all__ = ["ActorUpdate", "FixedPolicy", "require_no_tightening"]


class ActorUpdate(ABC):
    """One algorithm's actor update. Subclasses set :attr:`constrained` (whether a cost critic is trained and a
    cost signal is needed) and implement :meth:`from_config` and :meth:`step`."""

    constrained: ClassVar[bool] = True
    trains_critics: ClassVar[bool] = True
    needs_quasimetric: ClassVar[bool] = False
    own_reward: ClassVar[bool] = False
    learns: ClassVar[bool] = True

    def __init__(self, loss: LossModule | None):
        self.loss = loss

    @classmethod
    def make_actor(cls, in_key: str, in_dim: int, low: torch.Tensor, high: torch.Tensor, algo,
                   prior_key: str | None):
        """The policy (a TorchRL ``ProbabilisticActor`` writing ``action`` and ``action_log_prob``) on the
        ``in_dim`` features of ``in_key``, as a residual on pure pursuit towards ``prior_key`` if given."""
        return make_actor(in_key, in_dim, low, high, algo.hidden, prior_key, algo.pursuit_turn_gain,
                          algo.pursuit_speed)

    @classmethod
    def deployment_actor(cls, actor, low: torch.Tensor, high: torch.Tensor):
        """The actor as it acts on the robot: the Tanh-Normal's deterministic action without the distribution."""
        return DeterministicAction(actor, low, high)

    def write_reward(self, batch: TensorDictBase) -> None:
        """Write this algorithm's reward to ``("next", "shaped_reward")`` (only if :attr:`own_reward`)."""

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


def require_no_tightening(name: str, tightening) -> None:
    """Refuse a tightener for algorithm ``name``, which has no constraint to tighten."""
    if tightening.kind != "none":
        raise ValueError(f"algo.name={name} has no constraint to tighten: tightening.kind must be none, "
                         f"got {tightening.kind!r}")


class FixedPolicy(ActorUpdate):
    """A policy that never changes (a planner + controller, the random floor): subclasses give :meth:`make_actor`.
    The learner skips its update, and training runs no iterations."""

    constrained = False
    trains_critics = False
    learns = False

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> FixedPolicy:
        require_no_tightening(algo.name, tightening)
        if algo.shaping:
            raise ValueError(f"algo.name={algo.name} does not learn: algo.shaping must be false")
        return cls(None)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        raise RuntimeError(f"{type(self).__name__} does not learn: there are no advantages to estimate")

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        raise RuntimeError(f"{type(self).__name__} does not learn: there is no update step")
