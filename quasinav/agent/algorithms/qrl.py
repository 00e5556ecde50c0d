"""QRL (Wang, Torralba, Isola & Zhang, "Optimal Goal-Reaching Reinforcement Learning via Quasimetric Learning",
ICML 2023), re-implemented on our env: the quasimetric value and a goal-reaching actor, no CMDP constraint.

* **Value**: d(s, g), the learner's online quasimetric, trained with QRL's objective (maximise d over random
  pairs subject to ``d(s, s') <= c(s, a)`` on transitions: :class:`~quasinav.objectives.QuasimetricCostLoss`,
  ``quasimetric.loss=cost``). QRL's step cost is -1 per step (time); here it is the step's measured energy
  (``quasimetric.target=energy``, times ``quasimetric.cost_scale``), which is non-negative and so keeps the
  quasimetric property. The quasimetric reads what ``quasimetric.inputs`` gives it (world position by default).
* **Actor**: QRL's actor maximises ``Q(s, a; g) = -c(s, a) - d(s', g)`` through a learned latent dynamics model.
  Our learner is on-policy, so the actor instead climbs the same quantity on the transitions it collected: the
  one-step advantage ``A = -c(s, a) - d(s', g) + d(s, g)`` (with ``d(s', g) = 0`` where s' reached the goal),
  normalised per minibatch, in PPO's clipped surrogate. This is an adaptation, not QRL's model-based actor.
* **Safety**: none. QRL has no constraint, so unsafe steps are not penalised; an episode that flips simply ends
  (the quasimetric does not see the failure). No env reward is used at all.

Privileges: the same as the other learners' (onboard observation; no map, no soil classes, no energy model).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives import ClipPPOLoss

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import require_no_tightening
from quasinav.agent.algorithms.ppo import FirstOrderActorUpdate

__all__ = ["QRLActorUpdate", "quasimetric_advantage"]


def quasimetric_advantage(batch: TensorDictBase) -> torch.Tensor:
    """``-c(s, a) - d(s', g) + d(s, g)`` per step (shape of ``qm_distance``), ``d(s', g) = 0`` at the goal.

    Reads ``qm_distance`` at s and s' and ``("next", "qm_cost")`` and ``("next", "success")``.

    Example:
        >>> from tensordict import TensorDict
        >>> td = TensorDict({"qm_distance": torch.tensor([[5.0], [2.0]]),
        ...                  "next": {"qm_distance": torch.tensor([[4.0], [1.0]]), "qm_cost": torch.tensor([[0.5], [1.0]]),
        ...                           "success": torch.tensor([[False], [True]])}}, [2])
        >>> quasimetric_advantage(td).squeeze(-1).tolist()
        [0.5, 1.0]
    """
    nxt = batch["next"]
    reached = nxt["success"].reshape(nxt["qm_distance"].shape)
    to_go = torch.where(reached, torch.zeros_like(nxt["qm_distance"]), nxt["qm_distance"])
    return batch["qm_distance"] - nxt["qm_cost"].reshape(to_go.shape) - to_go


@register_algorithm("qrl")
class QRLActorUpdate(FirstOrderActorUpdate):
    """PPO's clipped surrogate on :func:`quasimetric_advantage`; the reward critic is not used (or trained)."""

    constrained = False
    trains_critics = False
    needs_quasimetric = True

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> QRLActorUpdate:
        require_no_tightening("qrl", tightening)
        loss = ClipPPOLoss(actor, critic, clip_epsilon=algo.clip_epsilon, critic_coeff=0.0, normalize_advantage=True)
        loss.set_keys(sample_log_prob="action_log_prob")
        return cls(loss, actor, lr=algo.actor_lr, epochs=algo.ppo_epochs, minibatch_size=algo.minibatch_size)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        batch.set(self.loss.tensor_keys.advantage, quasimetric_advantage(batch))
