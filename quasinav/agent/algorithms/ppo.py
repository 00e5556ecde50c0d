"""Unconstrained clip PPO (Schulman et al., 2017): the "just RL" baseline, on torchrl's ``ClipPPOLoss``.

:class:`FirstOrderActorUpdate` is the epoch/minibatch Adam loop that PPO-Lagrangian shares.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives import ClipPPOLoss, LossModule

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import ActorUpdate, require_no_tightening
from quasinav.agent.batches import minibatches

__all__ = ["FirstOrderActorUpdate", "PPOActorUpdate"]


class FirstOrderActorUpdate(ActorUpdate):
    """``epochs`` passes of Adam over shuffled minibatches of the clipped surrogate (+ entropy bonus), with the
    gradient norm clipped at 1. The critics are trained by the learner's critic update, so the loss is built
    without a critic term (``critic_coeff=0``)."""

    def __init__(self, loss: LossModule, actor, *, lr: float, epochs: int, minibatch_size: int):
        super().__init__(loss)
        self.actor, self.epochs, self.minibatch_size = actor, epochs, minibatch_size
        self.optim = torch.optim.Adam(actor.parameters(), lr=lr)

    def _descend(self, flat: TensorDictBase) -> dict[str, float]:
        for _ in range(self.epochs):
            for mb in minibatches(flat, self.minibatch_size):
                losses = self.loss(mb)
                total = losses["loss_objective"] + losses.get("loss_entropy", 0.0)
                self.optim.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.actor.parameters(), 1.0)
                self.optim.step()
        return {"ppo/loss_objective": losses["loss_objective"].item()}

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        return self._descend(flat)

    def state_dict(self) -> dict:
        return {"optim": self.optim.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.optim.load_state_dict(state["optim"])


@register_algorithm("ppo")
class PPOActorUpdate(FirstOrderActorUpdate):
    """Clip PPO with no constraint (no cost critic; ``tightening`` must be ``none``)."""

    constrained = False

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> PPOActorUpdate:
        require_no_tightening("ppo", tightening)
        loss = ClipPPOLoss(actor, critic, clip_epsilon=algo.clip_epsilon, critic_coeff=0.0)
        loss.set_keys(sample_log_prob="action_log_prob")
        loss.make_value_estimator(gamma=algo.gamma, lmbda=algo.gae_lambda)
        return cls(loss, actor, lr=algo.actor_lr, epochs=algo.ppo_epochs, minibatch_size=algo.minibatch_size)
