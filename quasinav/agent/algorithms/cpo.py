"""CPO (Achiam et al., 2017) with adaptive constraint tightening: QuasiNav's actor update, and plain ``cpo``.

The actor moves by :class:`~quasinav.safe.CPOStep` on :class:`~quasinav.objectives.CPOLoss` under the
constraint "per-step violation rate <= delta_v - m_k", with the margin ``m_k`` from the tightener
(``tightening`` config node; ``none`` gives the raw limit). ``quasinav`` and ``cpo`` share this update and
differ only in where the quasimetric enters the agent (``conf/algo/*.yaml``).
"""

from __future__ import annotations

from tensordict import TensorDictBase

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import ActorUpdate
from quasinav.objectives import CPOLoss
from quasinav.safe import CPOStep, constraint_active, episode_violation_stats, make_tightener

__all__ = ["CPOActorUpdate"]


@register_algorithm("quasinav", "cpo")
class CPOActorUpdate(ActorUpdate):
    """CPO's trust-region step on the tightened constraint.

    Args:
        actor, critic, cost_critic: the policy and its reward and cost critics.
        cost_limit: delta_v, the tolerated per-step violation rate.
        target_kl: the trust region's KL radius.
        gamma, gae_lambda: the GAE settings of both advantages.
        tightener: a :class:`~quasinav.safe.ConstraintTightener` for ``cost_limit``.
        fvp_subsample: the Fisher-vector products' stride over the batch (:class:`~quasinav.safe.CPOStep`).
    """

    def __init__(self, actor, critic, cost_critic, *, target_kl: float, gamma: float, gae_lambda: float,
                 tightener, fvp_subsample: int = 1):
        loss = CPOLoss(actor, critic, cost_critic)
        loss.set_keys(cost="unsafe")
        loss.make_value_estimator(gamma=gamma, lmbda=gae_lambda)
        super().__init__(loss)
        self.cpo_step = CPOStep(actor.parameters(), target_kl=target_kl, fvp_subsample=fvp_subsample)
        self.tightener = tightener

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> CPOActorUpdate:
        tightener = make_tightener(tightening.kind, algo.cost_limit, tightening)
        return cls(actor, critic, cost_critic, target_kl=algo.target_kl, gamma=algo.gamma,
                   gae_lambda=algo.gae_lambda, tightener=tightener, fvp_subsample=algo.fvp_subsample)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        self.loss.estimate_advantages(batch)

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        stats = episode_violation_stats(flat)
        tight = self.tightener.update(stats)
        info = self.cpo_step(self.loss, flat, c=tight.gap)
        out = {f"cpo/{k}": float(v) for k, v in info.to_dict().items()}
        out["safety/constraint_active"] = float(constraint_active(out["cpo/case"], out["cpo/nu"]))
        out.update({"safety/margin": tight.margin, "safety/limit": tight.limit, "safety/gap": tight.gap,
                    "safety/violation_rate": stats.rate_mean})
        return out

    def state_dict(self) -> dict:
        return {"tightener": self.tightener.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.tightener.load_state_dict(state["tightener"])
