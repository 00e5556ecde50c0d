"""PPO-Lagrangian: the first-order constrained baseline, with the same constraint tightening as CPO.

The multiplier ascends on the tightened gap ``c_k = J_C - (delta_v - m_k)`` each iteration (``tightening=none``
gives the plain PPO-Lagrangian of Ray et al., 2019); the actor descends on
:class:`~quasinav.objectives.PPOLagrangianLoss`.
"""

from __future__ import annotations

from tensordict import TensorDictBase

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.ppo import FirstOrderActorUpdate
from quasinav.objectives import PPOLagrangianLoss
from quasinav.safe import LagrangeMultiplier, episode_violation_stats, make_tightener

__all__ = ["PPOLagrangianActorUpdate"]


@register_algorithm("ppo_lag")
class PPOLagrangianActorUpdate(FirstOrderActorUpdate):
    """Dual ascent on the tightened constraint, then :class:`FirstOrderActorUpdate`'s Adam loop."""

    def __init__(self, loss: PPOLagrangianLoss, actor, *, multiplier: LagrangeMultiplier, tightener, **kwargs):
        super().__init__(loss, actor, **kwargs)
        self.multiplier, self.tightener = multiplier, tightener

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> PPOLagrangianActorUpdate:
        multiplier = LagrangeMultiplier(lr=algo.lagrangian_lr)
        loss = PPOLagrangianLoss(actor, critic, cost_critic, multiplier=multiplier, clip_epsilon=algo.clip_epsilon,
                                 critic_coeff=0.0, cost_critic_loss=False)
        loss.set_keys(cost="unsafe", sample_log_prob="action_log_prob")
        loss.make_value_estimator(gamma=algo.gamma, lmbda=algo.gae_lambda)
        return cls(loss, actor, multiplier=multiplier, tightener=make_tightener(tightening.kind, algo.cost_limit,
                                                                                tightening),
                   lr=algo.actor_lr, epochs=algo.ppo_epochs, minibatch_size=algo.minibatch_size)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        self.loss.estimate_advantages(batch)

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        stats = episode_violation_stats(flat)
        tight = self.tightener.update(stats)
        out = {"safety/lagrange_multiplier": self.multiplier.update(tight.gap),
               "safety/violation_rate": stats.rate_mean, "safety/margin": tight.margin, "safety/limit": tight.limit,
               "safety/gap": tight.gap}
        out.update(self._descend(flat))
        return out

    def state_dict(self) -> dict:
        return {**super().state_dict(), "multiplier": self.multiplier.state_dict(),
                "tightener": self.tightener.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict({"optim": state["optim"]})
        self.multiplier.load_state_dict(state["multiplier"])
        self.tightener.load_state_dict(state["tightener"])
