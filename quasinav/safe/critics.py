"""Cost-critic helpers shared by ``CPOLoss`` and ``PPOLagrangianLoss``: the cost GAE and critic MSE.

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

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives.utils import ValueEstimators, default_value_kwargs
from torchrl.objectives.value import GAE

__all__ = ["make_gae", "set_cost_gae_keys", "require_next", "critic_mse", "explained_variance"]


def make_gae(value_network: TensorDictModule, **hyperparams: Any) -> GAE:
    """A ``GAE`` on ``value_network`` with torchrl's GAE defaults overridden by ``hyperparams``."""
    return GAE(value_network=value_network, **{**default_value_kwargs(ValueEstimators.GAE), **hyperparams})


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


def critic_mse(
    td: TensorDictBase, net: TensorDictModule, value_key: NestedKey, target_key: NestedKey, l2: float = 0.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """``mean((V(s) - target)^2) + l2 * sum(w^2)`` and the (detached) explained variance."""
    pred = net(td.select(*net.in_keys).copy()).get(value_key)
    target = td.get(target_key).reshape(pred.shape)
    loss = (pred - target).pow(2).mean()
    if l2:
        loss = loss + l2 * sum(p.pow(2).sum() for p in net.parameters())
    return loss, explained_variance(pred.detach(), target)
