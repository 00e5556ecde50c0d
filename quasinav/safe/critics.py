"""Cost-critic helpers shared by ``CPOLoss`` and ``PPOLagrangianLoss``: the cost GAE and critic MSE.

:class:`CostCriticMixin` holds the value-estimation plumbing both losses share (reward and cost
GAEs, key forwarding, ``estimate_advantages``); the helpers below are its building blocks.

Example:
    >>> from torchrl.modules import MLP, ValueOperator
    >>> cost_critic = ValueOperator(MLP(3, 1, num_cells=[8]), in_keys=["observation"], out_keys=["cost_value"])
    >>> gae = make_gae(cost_critic, gamma=0.99, lmbda=0.97)
    >>> set_cost_gae_keys(gae, cost="unsafe", cost_advantage="cost_advantage",
    ...                   cost_value_target="cost_value_target", cost_value="cost_value",
    ...                   done="done", terminated="terminated")
    >>> gae.tensor_keys.reward
    'unsafe'
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Self

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives.utils import ValueEstimators, default_value_kwargs
from torchrl.objectives.value import GAE

__all__ = [
    "CostCriticMixin",
    "make_gae",
    "set_cost_gae_keys",
    "require_next",
    "value_mse",
    "critic_mse",
    "explained_variance",
]


def make_gae(value_network: TensorDictModule, **hyperparams: Any) -> GAE:
    """A ``GAE`` on ``value_network`` with torchrl's GAE defaults overridden by ``hyperparams``.

    ``deactivate_vmap`` defaults to True: the value network runs on s and on s' in two calls rather than once,
    vmapped, over their stack (the same values, without stacking the inputs).
    """
    kwargs = {**default_value_kwargs(ValueEstimators.GAE), "deactivate_vmap": True, **hyperparams}
    return GAE(value_network=value_network, **kwargs)


def set_cost_gae_keys(
    gae: GAE,
    *,
    cost: NestedKey,
    cost_advantage: NestedKey,
    cost_value_target: NestedKey,
    cost_value: NestedKey,
    done: NestedKey,
    terminated: NestedKey,
) -> None:
    """Point a GAE at the cost signal (read at ``("next", cost)``) and the cost-critic keys."""
    gae.set_keys(
        reward=cost,
        advantage=cost_advantage,
        value_target=cost_value_target,
        value=cost_value,
        done=done,
        terminated=terminated,
    )


def require_next(td: TensorDictBase, *keys: NestedKey) -> None:
    """Raise a ``KeyError`` naming the first ``("next", key)`` missing from ``td``."""
    for key in keys:
        nested = ("next", *key) if isinstance(key, tuple) else ("next", key)
        if nested not in td.keys(True):
            raise KeyError(f"{nested!r} not in the batch; point the loss at it with set_keys(...)")


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``1 - Var(target - pred) / Var(target)`` (0 when the target is constant)."""
    var = target.var()
    return 1 - (target - pred).var() / var if var > 0 else torch.zeros((), dtype=pred.dtype)


def value_mse(
    pred: torch.Tensor, target: torch.Tensor, l2: float = 0.0, params: Iterable[torch.Tensor] = ()
) -> torch.Tensor:
    """``mean((pred - target)^2) + l2 * sum(w^2)`` over ``params`` (``target`` is reshaped to ``pred``).

    Example:
        >>> value_mse(torch.tensor([[1.0], [2.0]]), torch.tensor([0.0, 2.0]))
        tensor(0.5000)
    """
    loss = (pred - target.reshape(pred.shape)).pow(2).mean()
    if l2:
        loss = loss + l2 * sum(p.pow(2).sum() for p in params)
    return loss


def critic_mse(
    td: TensorDictBase, net: TensorDictModule, value_key: NestedKey, target_key: NestedKey, l2: float = 0.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`value_mse` of ``V(s)`` (``net`` on ``td``) to ``td[target_key]`` and the (detached) explained variance."""
    pred = net(td.select(*net.in_keys).copy()).get(value_key)
    target = td.get(target_key).reshape(pred.shape)
    return value_mse(pred, target, l2, net.parameters()), explained_variance(pred.detach(), target)


class CostCriticMixin:
    """Reward GAE plus a cost GAE on ``cost_critic_network``, for a ``LossModule`` with cost keys.

    Put it before the ``LossModule`` base. The loss must set ``self._cost_value_estimator = None``
    in ``__init__``, call :meth:`_forward_cost_value_estimator_keys` from its
    ``_forward_value_estimator_keys`` and have the tensor keys ``advantage``, ``reward``,
    ``cost``, ``cost_advantage``, ``cost_value_target``, ``cost_value``, ``done`` and
    ``terminated``. Override :meth:`_make_reward_value_estimator` and
    :meth:`_reward_value_estimator_kwargs` to change how the reward GAE is built and called.
    """

    cost_critic_network: TensorDictModule
    _cost_value_estimator: GAE | None

    def make_value_estimator(
        self,
        value_type: ValueEstimators = None,
        *,
        cost_gamma: float | None = None,
        cost_lmbda: float | None = None,
        **hyperparams,
    ) -> Self:
        """Build the reward GAE and the cost GAE (reward key ``cost``); only GAE is supported.

        ``cost_gamma``/``cost_lmbda`` default to the reward ``gamma``/``lmbda``.
        """
        value_type = ValueEstimators.GAE if value_type is None else value_type
        if value_type != ValueEstimators.GAE:
            raise ValueError(f"{type(self).__name__} supports only ValueEstimators.GAE, got {value_type!r}")
        self._make_reward_value_estimator(value_type, **hyperparams)
        cost_hp = dict(hyperparams)
        cost_hp.update({k: v for k, v in (("gamma", cost_gamma), ("lmbda", cost_lmbda)) if v is not None})
        self._cost_value_estimator = make_gae(self.cost_critic_network, **cost_hp)
        self._forward_value_estimator_keys()
        return self

    def _make_reward_value_estimator(self, value_type: ValueEstimators, **hyperparams) -> None:
        """Set ``value_type`` and a :func:`make_gae` reward GAE on ``critic_network``."""
        self.value_type = value_type
        self._value_estimator = make_gae(self.critic_network, **hyperparams)

    @property
    def cost_value_estimator(self) -> GAE:
        """The cost GAE (built with the defaults on first access)."""
        if self._cost_value_estimator is None:
            self.make_value_estimator()
        return self._cost_value_estimator

    def _forward_cost_value_estimator_keys(self) -> None:
        """Point the cost GAE (if built) at the loss's cost keys."""
        if self._cost_value_estimator is not None:
            k = self.tensor_keys
            set_cost_gae_keys(
                self._cost_value_estimator,
                cost=k.cost,
                cost_advantage=k.cost_advantage,
                cost_value_target=k.cost_value_target,
                cost_value=k.cost_value,
                done=k.done,
                terminated=k.terminated,
            )

    def _reward_value_estimator_kwargs(self) -> dict[str, Any]:
        """Extra keyword arguments for the reward GAE call (none by default)."""
        return {}

    @torch.no_grad()
    def estimate_advantages(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write reward and cost advantages/targets in place where they are missing."""
        keys = tensordict.keys(True)
        if self.tensor_keys.advantage not in keys:
            require_next(tensordict, self.tensor_keys.reward)
            self.value_estimator(tensordict, **self._reward_value_estimator_kwargs())
        if self.tensor_keys.cost_advantage not in keys:
            require_next(tensordict, self.tensor_keys.cost)
            self.cost_value_estimator(tensordict)
        return tensordict
