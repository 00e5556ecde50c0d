"""REINFORCE (Williams, 1992): the Monte-Carlo policy gradient, with a batch-mean return baseline.

``loss_objective = -mean_t log pi(a_t | s_t) (G_t - b)`` over the real steps of a batch, where
``G_t = sum_k gamma^k r_{t+k}`` is the discounted return to the end of the episode (``("next", done)`` ends
it; no bootstrap: there is no critic) and ``b`` the mean of ``G_t`` over the batch. The returns need whole
episodes, so they are computed on the ``[N, T]`` batch by the loss's value estimator
(:class:`MonteCarloReturn`, torchrl's ``reward2go``) before the batch is flattened; the loss then reads
``value_target`` on any flat batch. The usual ``gamma^t`` weight of the exact gradient is dropped, as in most
implementations.

See :class:`ReinforceLoss` for an example.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule
from torchrl.objectives.value.functional import reward2go

__all__ = ["MonteCarloReturn", "ReinforceLoss"]


class MonteCarloReturn(TensorDictModuleBase):
    """Write ``value_target`` = the discounted return ``G_t`` of each step of a ``[..., T]`` batch of episodes
    (``G_t = r_t + gamma (1 - done_t) G_{t+1}``, read at ``("next", reward)`` and ``("next", done)``)."""

    def __init__(self, gamma: float, *, reward: NestedKey = "reward", done: NestedKey = "done",
                 value_target: NestedKey = "value_target"):
        super().__init__()
        if not 0 < gamma <= 1:
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        self.gamma = float(gamma)
        self.set_keys(reward=reward, done=done, value_target=value_target)

    def set_keys(self, *, reward: NestedKey | None = None, done: NestedKey | None = None,
                 value_target: NestedKey | None = None, **_) -> None:
        """Point the estimator at other keys (``reward`` and ``done`` are read under ``"next"``)."""
        self.reward_key = reward if reward is not None else self.reward_key
        self.done_key = done if done is not None else self.done_key
        self.value_target_key = value_target if value_target is not None else self.value_target_key
        self.in_keys = [("next", self.reward_key), ("next", self.done_key)]
        self.out_keys = [self.value_target_key]

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if tensordict.ndim < 1:
            raise ValueError("MonteCarloReturn needs a batch with a time dimension (the last batch dim)")
        reward = tensordict.get(("next", self.reward_key))
        done = tensordict.get(("next", self.done_key)).bool()
        tensordict.set(self.value_target_key, reward2go(reward, done.expand_as(reward), self.gamma, time_dim=-2))
        return tensordict


class ReinforceLoss(LossModule):
    """The REINFORCE score-function loss of ``actor_network`` on precomputed returns.

    Args:
        actor_network: a probabilistic actor (``get_dist``), e.g. torchrl's ``ProbabilisticActor``.

    Keyword Args:
        baseline: ``"batch_mean"`` (subtract the mean return of the batch: less variance, the same expected
            gradient up to the O(1/n) term of the sample's own share in the mean) or ``"none"``.

    Outputs: ``loss_objective``, ``mean_return`` and ``kl_approx`` (``mean(log pi_old - log pi)`` from the
    stored ``sample_log_prob``: how far the actor has moved from the one that collected the batch).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal
        >>> from quasinav.objectives import ReinforceLoss
        >>> _ = torch.manual_seed(0)
        >>> actor = ProbabilisticActor(
        ...     TensorDictModule(torch.nn.Sequential(MLP(2, 2, num_cells=[8]), NormalParamExtractor()),
        ...                      in_keys=["observation"], out_keys=["loc", "scale"]),
        ...     in_keys=["loc", "scale"], distribution_class=TanhNormal, return_log_prob=True,
        ...     log_prob_key="action_log_prob")
        >>> loss = ReinforceLoss(actor)
        >>> loss.set_keys(reward="sparse_reward", sample_log_prob="action_log_prob")
        >>> loss = loss.make_value_estimator(gamma=0.5)
        >>> with torch.no_grad():  # one episode of 3 steps, reward +1 at its end
        ...     batch = actor(TensorDict({"observation": torch.randn(1, 3, 2)}, batch_size=[1, 3]))
        >>> batch["next"] = TensorDict({"sparse_reward": torch.tensor([[[0.0], [0.0], [1.0]]]),
        ...                             "done": torch.tensor([[[False], [False], [True]]])}, [1, 3])
        >>> loss.value_estimator(batch)["value_target"].flatten().tolist()
        [0.25, 0.5, 1.0]
        >>> out = loss(batch.reshape(-1))
        >>> round(out["mean_return"].item(), 4), abs(out["kl_approx"].item()) < 1e-5
        (0.5833, True)
        >>> out["loss_objective"].backward()
    """

    @dataclass
    class _AcceptedKeys:
        """Tensordict keys read by the loss and its return estimator.

        Attributes:
            value_target: the return ``G_t`` (written by the value estimator). Defaults to ``"value_target"``.
            sample_log_prob: the collecting actor's log-probability of the action (diagnostics only).
                Defaults to ``"sample_log_prob"``.
            action: the action taken. Defaults to ``"action"``.
            reward: the reward, read at ``("next", reward)``. Defaults to ``"reward"``.
            done: the end of an episode, read at ``("next", done)``. Defaults to ``"done"``.
            terminated: accepted for symmetry with torchrl's losses; a Monte-Carlo return does not bootstrap,
                so it ends at ``done`` whether the episode terminated or was truncated. Defaults to
                ``"terminated"``.
        """

        value_target: NestedKey = "value_target"
        sample_log_prob: NestedKey = "sample_log_prob"
        action: NestedKey = "action"
        reward: NestedKey = "reward"
        done: NestedKey = "done"
        terminated: NestedKey = "terminated"

    default_keys = _AcceptedKeys
    BASELINES = ("batch_mean", "none")

    def __init__(self, actor_network, *, baseline: str = "batch_mean"):
        super().__init__()
        if baseline not in self.BASELINES:
            raise ValueError(f"ReinforceLoss baseline must be one of {self.BASELINES}, got {baseline!r}")
        self.actor_network, self.baseline = actor_network, baseline

    @property
    def in_keys(self) -> list[NestedKey]:
        k = self.tensor_keys
        return [*self.actor_network.in_keys, k.action, k.sample_log_prob, k.value_target]

    @property
    def out_keys(self) -> list[str]:
        return ["loss_objective", "mean_return", "kl_approx"]

    def make_value_estimator(self, value_type=None, *, gamma: float) -> ReinforceLoss:
        """The Monte-Carlo return estimator (the only one: there is no critic to bootstrap from)."""
        if value_type is not None:
            raise ValueError(f"ReinforceLoss estimates Monte-Carlo returns only, got value_type={value_type!r}")
        k = self.tensor_keys
        self._value_estimator = MonteCarloReturn(gamma, reward=k.reward, done=k.done, value_target=k.value_target)
        return self

    def _default_value_estimator(self):
        raise RuntimeError("ReinforceLoss needs its discount: call make_value_estimator(gamma=...) first")

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        if self._value_estimator is not None:
            k = self.tensor_keys
            self._value_estimator.set_keys(reward=k.reward, done=k.done, value_target=k.value_target)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        k = self.tensor_keys
        ret = tensordict.get(k.value_target).reshape(-1)
        advantage = ret - ret.mean() if self.baseline == "batch_mean" else ret
        log_prob = self.actor_network.get_dist(tensordict).log_prob(tensordict.get(k.action)).reshape(-1)
        with torch.no_grad():
            kl = (tensordict.get(k.sample_log_prob).reshape(-1) - log_prob).mean()
        return TensorDict({"loss_objective": -(log_prob * advantage).mean(), "mean_return": ret.mean(),
                           "kl_approx": kl}, batch_size=[])
