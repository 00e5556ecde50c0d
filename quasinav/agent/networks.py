"""The agent's networks: Tanh-Normal actor, reward and cost critics, and the online quasimetric d(s, g).

How the quasimetric enters the agent (each switchable; the ``no_embedding`` ablation turns all off):

* features -- ``policy_input`` = [observation, psi(s), d(s, g)] for actor and critics (detached, so only
  the quasimetric loss trains psi);
* value baseline -- ``V(s, g) = -w * d(s, g) + residual(policy_input)`` with a learned scale w;
* shaping -- ``r' = r + gamma * Phi(s') * (1 - terminated) - Phi(s)`` with ``Phi(s) = -w_shape * d(s, g)``,
  which leaves the optimal policy unchanged (Ng et al., 1999).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from torch import nn
from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator

from quasinav.quasimetrics import AsymmetricNormHead, IQEHead, StateActionEmbedding, SumHead

__all__ = ["Concat", "QuasimetricModel", "QuasimetricFeatures", "ResidualQuasimetricValue", "make_actor",
           "make_critic", "make_head"]


def make_head(name: str, dim: int, components: int):
    """The quasimetric head by config name: ``asym_norm`` (the paper's d_H), ``iqe`` or ``sum`` (d_H + IQE)."""
    if name == "asym_norm":
        return AsymmetricNormHead(dim)
    if name == "iqe":
        return IQEHead(dim, components=components)
    if name == "sum":
        return SumHead(AsymmetricNormHead(dim), IQEHead(dim, components=components))
    raise ValueError(f"unknown quasimetric head {name!r}; expected asym_norm, iqe or sum")


class QuasimetricModel(nn.Module):
    """psi(s) (a :class:`StateActionEmbedding` on ``qm_state``) and a head: ``distance(s, g)``."""

    def __init__(self, head: str, dim: int, components: int, hidden: int, state_dim: int = 3, action_dim: int = 2):
        super().__init__()
        self.embedding = StateActionEmbedding(state_dim, action_dim, dim, hidden=(hidden, hidden))
        self.head = make_head(head, dim, components)

    def distance(self, state: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.head(self.embedding.embed_state(state), self.embedding.embed_state(goal))


class QuasimetricFeatures(TensorDictModuleBase):
    """Write detached ``qm_embedding`` = psi(s) and ``qm_distance`` = d(s, g) (shape [..., 1])."""

    in_keys = ["qm_state", "qm_goal"]
    out_keys = ["qm_embedding", "qm_distance"]

    def __init__(self, model: QuasimetricModel):
        super().__init__()
        self.model = model

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        state, goal = tensordict.get("qm_state"), tensordict.get("qm_goal")
        emb = self.model.embedding.embed_state(state)
        tensordict.set("qm_embedding", emb)
        tensordict.set("qm_distance", self.model.head(emb, self.model.embedding.embed_state(goal)).unsqueeze(-1))
        return tensordict


class ResidualQuasimetricValue(nn.Module):
    """``V = -w * d + MLP(x)``: the quasimetric value baseline with a learned residual."""

    def __init__(self, in_dim: int, hidden: int):
        super().__init__()
        self.residual = MLP(in_features=in_dim, out_features=1, num_cells=[hidden, hidden], activation_class=nn.Tanh)
        self.log_w = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor, distance: torch.Tensor) -> torch.Tensor:
        return self.residual(x) - self.log_w.exp() * distance


def make_actor(in_key: str, in_dim: int, low: torch.Tensor, high: torch.Tensor, hidden: int) -> ProbabilisticActor:
    """Goal-conditioned Tanh-Normal policy over (v, omega) within the bounds ``low``/``high`` (2,)."""
    net = nn.Sequential(
        MLP(in_features=in_dim, out_features=4, num_cells=[hidden, hidden], activation_class=nn.Tanh),
        NormalParamExtractor(scale_mapping="biased_softplus_0.5"),
    )
    module = TensorDictModule(net, in_keys=[in_key], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module, in_keys=["loc", "scale"], distribution_class=TanhNormal,
        distribution_kwargs={"low": low, "high": high}, return_log_prob=True, log_prob_key="action_log_prob",
    )


def make_critic(in_key: str, in_dim: int, hidden: int, out_key: str, quasimetric_baseline: bool):
    """A critic writing ``out_key``; with ``quasimetric_baseline`` it is ``-w d(s, g) + residual``."""
    if quasimetric_baseline:
        return TensorDictModule(ResidualQuasimetricValue(in_dim, hidden), in_keys=[in_key, "qm_distance"],
                                out_keys=[out_key])
    net = MLP(in_features=in_dim, out_features=1, num_cells=[hidden, hidden], activation_class=nn.Tanh)
    return ValueOperator(net, in_keys=[in_key], out_keys=[out_key])


class Concat(TensorDictModuleBase):
    """Concatenate ``in_keys`` along the last dim into ``out_key``."""

    def __init__(self, in_keys: list[str], out_key: str):
        super().__init__()
        self.in_keys, self.out_keys = list(in_keys), [out_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], torch.cat([tensordict.get(k) for k in self.in_keys], dim=-1))
        return tensordict
