"""PPO-Lagrangian: PPO clip on the penalised advantage ``(A_R - lam A_C) / (1 + lam)``.

The multiplier ``lam`` is a controller from :mod:`quasinav.safe.lagrange` (plain dual ascent or
PID), updated by the training loop once per batch with the constraint gap
(``loss.multiplier.update(stats.rate_mean - limit)``); the loss only reads ``multiplier.value``.
The reward advantage is standardised, the cost advantage only centred (as for CPO).

See :class:`PPOLagrangianLoss` for an example.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.utils import ValueEstimators
from torchrl.objectives.value import GAE

from quasinav.safe.critics import CostCriticMixin, critic_mse
from quasinav.safe.lagrange import LagrangeMultiplier, PIDLagrangeMultiplier

__all__ = ["PPOLagrangianLoss"]


class PPOLagrangianLoss(CostCriticMixin, ClipPPOLoss):
    """``ClipPPOLoss`` on the Lagrangian advantage, plus a cost critic.

    Args:
        actor_network, critic_network: as for ``ClipPPOLoss``.
        cost_critic_network: cost critic writing ``cost_value``.
        multiplier: a ``LagrangeMultiplier`` or ``PIDLagrangeMultiplier``.
        normalize_advantage: standardise the reward advantage before combining.
        cost_critic_loss: also return the cost critic's ``loss_cost_critic`` (and its explained variance); off
            where another update fits the cost critic (the learner's), so no discarded loss is computed.
        **ppo_kwargs: forwarded to ``ClipPPOLoss`` (``clip_epsilon``, ``entropy_coeff``, ...); its
            own advantage normalisation is off, the combination is normalised here.

    Extra outputs: ``lagrange_multiplier`` and, with ``cost_critic_loss``, ``loss_cost_critic`` and
    ``cost_explained_variance``.

    As for :class:`~quasinav.objectives.CPOLoss`, :meth:`make_value_estimator` builds the reward GAE
    (``ClipPPOLoss``'s) and a cost GAE on ``("next", cost)``, and :meth:`estimate_advantages` (called by
    ``forward``) fills ``cost_advantage``/``cost_value_target`` where the batch lacks them.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator
        >>> from quasinav.objectives import PPOLagrangianLoss
        >>> from quasinav.safe import PIDLagrangeMultiplier
        >>> _ = torch.manual_seed(0)
        >>> actor = ProbabilisticActor(
        ...     TensorDictModule(torch.nn.Sequential(MLP(2, 2, num_cells=[8]), NormalParamExtractor()),
        ...                      in_keys=["observation"], out_keys=["loc", "scale"]),
        ...     in_keys=["loc", "scale"], distribution_class=TanhNormal, return_log_prob=True)
        >>> critic = ValueOperator(MLP(2, 1, num_cells=[8]), in_keys=["observation"])
        >>> cost_critic = ValueOperator(MLP(2, 1, num_cells=[8]), in_keys=["observation"], out_keys=["cost_value"])
        >>> loss = PPOLagrangianLoss(actor, critic, cost_critic, multiplier=PIDLagrangeMultiplier(), clip_epsilon=0.2)
        >>> loss.set_keys(cost="unsafe")  # the constraint signal is read at ("next", "unsafe")
        >>> loss = loss.make_value_estimator(gamma=0.99, lmbda=0.95, cost_lmbda=0.97)
        >>> with torch.no_grad():  # 4 steps of one action dimension: action, its log-prob, loc/scale
        ...     batch = actor(TensorDict({"observation": torch.randn(4, 2)}, batch_size=[4]))
        >>> batch["next"] = TensorDict({
        ...     "observation": torch.randn(4, 2), "reward": torch.randn(4, 1),
        ...     "unsafe": torch.tensor([[1.0], [0.0], [0.0], [1.0]]),
        ...     "done": torch.tensor([[False], [False], [False], [True]]),
        ...     "terminated": torch.tensor([[False], [False], [False], [True]]),
        ... }, batch_size=[4])
        >>> "cost_advantage" in loss.estimate_advantages(batch.clone()).keys()
        True

        One forward pass with the multiplier at 0 (plain PPO on the reward), then the loop's dual
        update with the observed violation rate minus the limit, which raises it:

        >>> out = loss(batch)
        >>> out["lagrange_multiplier"].item(), round(out["mean_ratio"].item(), 6)
        (0.0, 1.0)
        >>> sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        >>> loss.multiplier.update(0.5 - 0.05) > 0
        True
    """

    @dataclass
    class _AcceptedKeys(ClipPPOLoss._AcceptedKeys):
        cost_advantage: NestedKey = "cost_advantage"
        cost_value_target: NestedKey = "cost_value_target"
        cost_value: NestedKey = "cost_value"
        cost: NestedKey = "cost"

    default_keys = _AcceptedKeys
    cost_critic_network: TensorDictModule

    def __init__(
        self,
        actor_network,
        critic_network: TensorDictModule,
        cost_critic_network: TensorDictModule,
        *,
        multiplier: LagrangeMultiplier | PIDLagrangeMultiplier,
        normalize_advantage: bool = True,
        cost_critic_loss: bool = True,
        **ppo_kwargs,
    ):
        self._cost_value_estimator: GAE | None = None
        super().__init__(actor_network, critic_network, normalize_advantage=False, **ppo_kwargs)
        self.cost_critic_network = cost_critic_network
        self.multiplier = multiplier
        self.normalize_reward_advantage = normalize_advantage
        self.cost_critic_loss = cost_critic_loss

    @property
    def out_keys(self):
        cost = ["loss_cost_critic", "cost_explained_variance"] if self.cost_critic_loss else []
        return [*super().out_keys, *cost, "lagrange_multiplier"]

    @out_keys.setter
    def out_keys(self, values):
        self._out_keys = values

    def _make_reward_value_estimator(self, value_type: ValueEstimators, **hyperparams) -> None:
        """The reward GAE is ``ClipPPOLoss``'s."""
        ClipPPOLoss.make_value_estimator(self, value_type, **hyperparams)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        super()._forward_value_estimator_keys(**kwargs)
        self._forward_cost_value_estimator_keys()

    def _reward_value_estimator_kwargs(self) -> dict:
        """Run the reward GAE on the detached critic parameters, as ``ClipPPOLoss`` does."""
        return {
            "params": self._cached_critic_network_params_detached,
            "target_params": self.target_critic_network_params,
        }

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        k = self.tensor_keys
        td = self.estimate_advantages(tensordict.copy())
        adv = td.get(k.advantage)
        if self.normalize_reward_advantage and adv.numel() > 1:
            adv = (adv - adv.mean()) / adv.std().clamp_min(1e-8)
        cost_adv = td.get(k.cost_advantage)
        lam = float(self.multiplier.value)
        td.set(k.advantage, (adv - lam * (cost_adv - cost_adv.mean())) / (1 + lam))
        out = super().forward(td)
        if self.cost_critic_loss:
            loss_cost_critic, cost_ev = critic_mse(td, self.cost_critic_network, k.cost_value, k.cost_value_target)
            out.set("loss_cost_critic", loss_cost_critic)
            out.set("cost_explained_variance", cost_ev)
        out.set("lagrange_multiplier", torch.tensor(lam))
        return out
