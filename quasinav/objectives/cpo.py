"""CPO surrogates, KL and critic losses as a TorchRL ``LossModule``.

The actor step itself (CG, dual, line search) is :class:`quasinav.safe.CPOStep`; this module
only provides differentiable quantities. Only the critic terms carry the ``loss_`` prefix, so
``sum(v for k, v in out.items() if k.startswith("loss_"))`` is a critic-only objective.

See :class:`CPOLoss` for an example.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule
from torchrl.objectives.utils import ValueEstimators
from torchrl.objectives.value import GAE

from quasinav.safe.critics import CostCriticMixin, critic_mse

__all__ = ["CPOLoss"]


class CPOLoss(CostCriticMixin, LossModule):
    """Surrogates ``mean(ratio * A)``, analytic KL and critic MSEs for CPO/TRPO/PCPO.

    Args:
        actor_network: a ``ProbabilisticActor`` whose distribution has an analytic KL
            (``TanhNormal``, ``IndependentNormal``); the old distribution is rebuilt from the
            stored parameters (``loc``/``scale``) with ``build_dist_from_params``.
        critic_network: reward critic writing ``state_value``.
        cost_critic_network: cost critic writing ``cost_value``.
        normalize_advantage: standardise the reward advantage (the cost advantage is only
            centred, never scaled, so ``c + b^T x`` keeps its units).
        critic_l2: L2 penalty on the critic weights, added to each critic loss.

    Outputs: ``surrogate_reward``, ``surrogate_cost``, ``kl`` (differentiable, *not* ``loss_``),
    ``loss_critic``, ``loss_cost_critic``, and detached diagnostics ``entropy``
    (``-mean log pi(a)``), ``ratio_max``, ``explained_variance``, ``cost_explained_variance``.

    The advantages come from two GAEs (:meth:`make_value_estimator`): the reward critic's on
    ``("next", "reward")`` and the cost critic's on ``("next", cost)``, the key given by
    ``set_keys(cost=...)``. :meth:`estimate_advantages` writes ``advantage``/``value_target`` and
    ``cost_advantage``/``cost_value_target`` where the batch lacks them (``forward`` calls it on a copy),
    so precomputed advantages are used as they are.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator
        >>> from quasinav.objectives import CPOLoss
        >>> _ = torch.manual_seed(0)
        >>> actor = ProbabilisticActor(
        ...     TensorDictModule(torch.nn.Sequential(MLP(3, 4, num_cells=[8]), NormalParamExtractor()),
        ...                      in_keys=["observation"], out_keys=["loc", "scale"]),
        ...     in_keys=["loc", "scale"], distribution_class=TanhNormal, return_log_prob=True)
        >>> critic = ValueOperator(MLP(3, 1, num_cells=[8]), in_keys=["observation"])
        >>> cost_critic = ValueOperator(MLP(3, 1, num_cells=[8]), in_keys=["observation"], out_keys=["cost_value"])
        >>> loss = CPOLoss(actor, critic, cost_critic)
        >>> loss.set_keys(cost="unsafe")  # the constraint signal is read at ("next", "unsafe")
        >>> loss = loss.make_value_estimator(gamma=0.99, lmbda=0.95, cost_gamma=0.99, cost_lmbda=0.97)

        A batch of 6 steps: the actor writes ``action``, ``action_log_prob`` and the old policy's
        ``loc``/``scale``; the env gives the next observation, reward, cost signal and done flags.

        >>> with torch.no_grad():
        ...     batch = actor(TensorDict({"observation": torch.randn(6, 3)}, batch_size=[6]))
        >>> batch["next"] = TensorDict({
        ...     "observation": torch.randn(6, 3), "reward": torch.randn(6, 1),
        ...     "unsafe": torch.tensor([[0.0], [1.0], [0.0], [0.0], [1.0], [0.0]]),
        ...     "done": torch.zeros(6, 1, dtype=torch.bool), "terminated": torch.zeros(6, 1, dtype=torch.bool),
        ... }, batch_size=[6])
        >>> td = loss.estimate_advantages(batch.clone())  # fills both advantages and value targets
        >>> td["cost_advantage"].shape, td["cost_value_target"].shape
        (torch.Size([6, 1]), torch.Size([6, 1]))

        One forward pass: at the parameters that collected the batch the KL is 0 and every ratio 1.
        The critic losses (``loss_*``) make a critic-only objective; the surrogates and the KL feed
        :class:`~quasinav.safe.CPOStep`.

        >>> out = loss(batch)
        >>> round(out["kl"].item(), 6), round(out["ratio_max"].item(), 6)
        (0.0, 1.0)
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_cost_critic', 'loss_critic']
        >>> sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        >>> all(p.grad is None for p in actor.parameters()), all(p.grad is not None for p in critic.parameters())
        (True, True)
    """

    @dataclass
    class _AcceptedKeys:
        advantage: NestedKey = "advantage"
        value_target: NestedKey = "value_target"
        value: NestedKey = "state_value"
        cost_advantage: NestedKey = "cost_advantage"
        cost_value_target: NestedKey = "cost_value_target"
        cost_value: NestedKey = "cost_value"
        sample_log_prob: NestedKey = "action_log_prob"
        action: NestedKey = "action"
        reward: NestedKey = "reward"
        cost: NestedKey = "cost"
        done: NestedKey = "done"
        terminated: NestedKey = "terminated"

    default_keys = _AcceptedKeys
    default_value_estimator = ValueEstimators.GAE

    actor_network: TensorDictModule
    critic_network: TensorDictModule
    cost_critic_network: TensorDictModule

    def __init__(
        self,
        actor_network: TensorDictModule,
        critic_network: TensorDictModule,
        cost_critic_network: TensorDictModule,
        *,
        normalize_advantage: bool = True,
        critic_l2: float = 0.0,
    ):
        super().__init__()
        if critic_l2 < 0:
            raise ValueError(f"critic_l2 must be >= 0, got {critic_l2!r}")
        self.actor_network = actor_network
        self.critic_network = critic_network
        self.cost_critic_network = cost_critic_network
        self.normalize_advantage = normalize_advantage
        self.critic_l2 = float(critic_l2)
        self._cost_value_estimator: GAE | None = None

    @property
    def in_keys(self) -> list[NestedKey]:
        k = self.tensor_keys
        keys = [k.action, k.sample_log_prob, ("next", k.reward), ("next", k.cost), ("next", k.done)]
        keys += [("next", k.terminated)]
        for net in (self.actor_network, self.critic_network, self.cost_critic_network):
            keys += [key for key in net.in_keys if key not in keys]
        return keys

    @property
    def out_keys(self) -> list[str]:
        return [
            "surrogate_reward",
            "surrogate_cost",
            "kl",
            "loss_critic",
            "loss_cost_critic",
            "entropy",
            "ratio_max",
            "explained_variance",
            "cost_explained_variance",
        ]

    # -- value estimation (make_value_estimator, estimate_advantages: CostCriticMixin) ------
    def _forward_value_estimator_keys(self, **kwargs) -> None:
        k = self.tensor_keys
        if self._value_estimator is not None:
            self._value_estimator.set_keys(
                advantage=k.advantage,
                value_target=k.value_target,
                value=k.value,
                reward=k.reward,
                done=k.done,
                terminated=k.terminated,
            )
        self._forward_cost_value_estimator_keys()

    # -- actor quantities -------------------------------------------------------------------
    def _advantages(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        adv = td.get(self.tensor_keys.advantage).reshape(td.batch_size)
        if self.normalize_advantage and adv.numel() > 1:
            adv = (adv - adv.mean()) / adv.std().clamp_min(1e-8)
        cost_adv = td.get(self.tensor_keys.cost_advantage).reshape(td.batch_size)
        return adv, cost_adv - cost_adv.mean()

    def surrogates(self, tensordict: TensorDictBase) -> TensorDict:
        """``surrogate_reward``, ``surrogate_cost``, ``kl`` and ``ratio`` at the current actor parameters.

        Needs advantages in ``tensordict`` (see :meth:`estimate_advantages`). This is the fast
        path of the line search: no critic is evaluated.
        """
        adv, cost_adv = self._advantages(tensordict)
        old_log_prob = tensordict.get(self.tensor_keys.sample_log_prob).reshape(tensordict.batch_size)
        if old_log_prob.requires_grad:
            raise RuntimeError(f"stored {self.tensor_keys.sample_log_prob!r} requires grad")
        old_dist = self.actor_network.build_dist_from_params(tensordict)
        dist = self.actor_network.get_dist(tensordict.copy())
        log_prob = dist.log_prob(tensordict.get(self.tensor_keys.action)).reshape(tensordict.batch_size)
        ratio = torch.exp(log_prob - old_log_prob)
        kl = torch.distributions.kl_divergence(old_dist, dist).reshape(tensordict.batch_size)
        return TensorDict(
            {
                "surrogate_reward": (ratio * adv).mean(),
                "surrogate_cost": (ratio * cost_adv).mean(),
                "kl": kl.mean(),
                "ratio": ratio,
                "log_prob": log_prob,
            }
        )

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        td = self.estimate_advantages(tensordict.copy())
        sur = self.surrogates(td)
        k = self.tensor_keys
        loss_critic, ev = critic_mse(td, self.critic_network, k.value, k.value_target, self.critic_l2)
        loss_cost_critic, cost_ev = critic_mse(
            td, self.cost_critic_network, k.cost_value, k.cost_value_target, self.critic_l2
        )
        return TensorDict(
            {
                "surrogate_reward": sur["surrogate_reward"],
                "surrogate_cost": sur["surrogate_cost"],
                "kl": sur["kl"],
                "loss_critic": loss_critic,
                "loss_cost_critic": loss_cost_critic,
                "entropy": -sur["log_prob"].detach().mean(),
                "ratio_max": sur["ratio"].detach().max(),
                "explained_variance": ev,
                "cost_explained_variance": cost_ev,
            }
        )
