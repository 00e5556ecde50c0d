"""The agent's networks: Tanh-Normal actor, reward and cost critics, and the online quasimetric d(s, g).

How the quasimetric enters the agent (each switchable; the ``no_embedding`` ablation turns all off):

* features -- ``policy_input`` = [observation, psi(s), d(s, g)] for actor and critics (detached, so only
  the quasimetric loss trains psi);
* value baseline -- ``V(s, g) = -w * d(s, g) + residual(policy_input)`` with a learned scale w;
* shaping -- ``r' = r + w_shape * (d(s, g) - d(s', g))``: the potential ``Phi = -w_shape * d`` of Ng et al.
  (1999) with gamma = 1 and Phi kept at terminal states. The textbook form (gamma < 1, Phi = 0 at terminal
  states) pays ``+w d(s, g)`` for *failing* far from the goal and ``(1 - gamma) w d`` per step for standing
  still; both made CPO learn to stop (measured). With gamma = 1 the shaping sums to the progress
  ``d(s_0, g) - d(s_T, g)`` of an episode.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from torch import nn
from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator

from quasinav.agent.modules import LeanModule
from quasinav.costs import EnergyConfig
from quasinav.quasimetrics import StateActionEmbedding, make_head
from quasinav.transforms.quasimetric_state import QM_FRAMES, local_frame, qm_state_size

__all__ = ["DEFAULT_PURSUIT_SPEED", "DEFAULT_TURN_GAIN", "PursuitPrior", "QuasimetricModel", "QuasimetricFeatures",
           "ResidualQuasimetricValue", "make_actor", "policy_distribution", "make_critic"]

DEFAULT_TURN_GAIN = 2.0  # the pursuit prior's turn rate, rad/s per rad of bearing
DEFAULT_PURSUIT_SPEED = EnergyConfig().nominal_speed  # m/s: the pursuit prior drives at the oracle's nominal speed


class QuasimetricModel(nn.Module):
    """psi(s) (a :class:`StateActionEmbedding` on ``qm_state``) and a head: ``distance(s, g)``.

    ``inputs`` names what ``qm_state`` holds and sets its size; ``frame`` (``"world"`` or ``"local"``) is the
    frame pairs are compared in (both: :mod:`quasinav.transforms.quasimetric_state`).
    """

    def __init__(self, head: str, dim: int, components: int, hidden: int, inputs: str = "position",
                 action_dim: int = 2, frame: str = "world"):
        super().__init__()
        if frame not in QM_FRAMES:
            raise ValueError(f"quasimetric frame must be one of {QM_FRAMES}, got {frame!r}")
        self.inputs, self.frame = inputs, frame
        self.embedding = StateActionEmbedding(qm_state_size(inputs), action_dim, dim, hidden=(hidden, hidden))
        self.head = make_head(head, dim, components)

    @classmethod
    def from_config(cls, q) -> QuasimetricModel:
        """Build from the ``quasimetric`` config node."""
        return cls(q.head, q.dim, q.components, q.hidden, q.inputs, frame=q.frame)

    def framed(self, state: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The pair (state, goal) in the model's frame (unchanged in the world frame)."""
        if self.frame == "world":
            return state, goal
        return local_frame(state, state), local_frame(goal, state)

    def distance(self, state: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        state, goal = self.framed(state, goal)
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
        state, goal = self.model.framed(tensordict.get("qm_state"), tensordict.get("qm_goal"))
        emb, goal = self.model.embedding.embed_state(torch.stack([state, goal])).unbind(0)
        tensordict.set("qm_embedding", emb)
        tensordict.set("qm_distance", self.model.head(emb, goal).unsqueeze(-1))
        return tensordict


class ResidualQuasimetricValue(nn.Module):
    """``V = -w * d + MLP(x)``: the quasimetric value baseline with a learned residual."""

    def __init__(self, in_dim: int, hidden: int):
        super().__init__()
        self.residual = MLP(in_features=in_dim, out_features=1, num_cells=[hidden, hidden], activation_class=nn.Tanh)
        self.log_w = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor, distance: torch.Tensor) -> torch.Tensor:
        return self.residual(x) - self.log_w.exp() * distance


class PursuitPrior(nn.Module):
    """Residual actor head: the Tanh-Normal's ``loc`` is a pure-pursuit command towards a steering point plus
    the MLP's correction (residual RL, Johannink et al., 2019), in the distribution's pre-tanh space.

    The prior drives at ``speed`` times the cosine of the bearing ``b`` to the point (0 when it lies behind)
    and turns at ``turn_gain * b``, clipped to the action bounds; the MLP learns everything else (speed on
    slopes, keeping clear of unsafe ground, when to deviate). ``steer`` is the body-frame (forward, left)
    offset to the point (``route_vector`` or ``goal_vector``).
    """

    def __init__(self, net: nn.Module, low: torch.Tensor, high: torch.Tensor, speed: float = DEFAULT_PURSUIT_SPEED,
                 turn_gain: float = DEFAULT_TURN_GAIN):
        super().__init__()
        self.net, self.speed, self.turn_gain = net, speed, turn_gain
        self.register_buffer("low", low.float())
        self.register_buffer("high", high.float())
        self.params = NormalParamExtractor(scale_mapping="biased_softplus_0.5")

    def prior(self, steer: torch.Tensor) -> torch.Tensor:
        """The pursuit command (v, omega) towards the body-frame point ``steer[..., :2]``."""
        bearing = torch.atan2(steer[..., 1], steer[..., 0])
        command = torch.stack([self.speed * bearing.cos().clamp_min(0.0), self.turn_gain * bearing], -1)
        return torch.minimum(torch.maximum(command, self.low), self.high)

    def forward(self, x: torch.Tensor, steer: torch.Tensor):
        loc, scale = self.params(self.net(x))
        unit = 2 * (self.prior(steer) - self.low) / (self.high - self.low) - 1
        return loc + torch.atanh(unit.clamp(-0.95, 0.95)), scale


def make_actor(in_key: str, in_dim: int, low: torch.Tensor, high: torch.Tensor, hidden: int,
               prior_key: str | None = None, turn_gain: float = DEFAULT_TURN_GAIN,
               speed: float = DEFAULT_PURSUIT_SPEED) -> ProbabilisticActor:
    """Goal-conditioned Tanh-Normal policy over (v, omega) within the bounds ``low``/``high`` (2,).

    With ``prior_key`` (a body-frame steering offset) the policy is a residual on :class:`PursuitPrior`, driving
    at ``speed`` m/s and turning at ``turn_gain`` rad/s per rad of bearing.
    """
    mlp = MLP(in_features=in_dim, out_features=4, num_cells=[hidden, hidden], activation_class=nn.Tanh)
    if prior_key is None:
        net = nn.Sequential(mlp, NormalParamExtractor(scale_mapping="biased_softplus_0.5"))
        module = LeanModule(net, in_keys=[in_key], out_keys=["loc", "scale"])
    else:
        module = LeanModule(PursuitPrior(mlp, low, high, speed=speed, turn_gain=turn_gain), in_keys=[in_key, prior_key],
                            out_keys=["loc", "scale"])
    return policy_distribution(module, low, high)


def policy_distribution(params_module, low: torch.Tensor, high: torch.Tensor, distribution_class=TanhNormal,
                        **distribution_kwargs) -> ProbabilisticActor:
    """The ``ProbabilisticActor`` every policy here is: ``distribution_class`` (default Tanh-Normal) on the ``loc``
    and ``scale`` that ``params_module`` writes, within ``low``/``high``, logging ``action_log_prob``."""
    return ProbabilisticActor(
        params_module, in_keys=["loc", "scale"], distribution_class=distribution_class,
        distribution_kwargs={"low": low, "high": high, **distribution_kwargs}, return_log_prob=True,
        log_prob_key="action_log_prob",
    )


def make_critic(in_key: str, in_dim: int, hidden: int, out_key: str, distance_key: str | None = None):
    """A critic writing ``out_key``; with a ``distance_key`` (the quasimetric baseline) it is ``-w d + residual``."""
    if distance_key is not None:
        return TensorDictModule(ResidualQuasimetricValue(in_dim, hidden), in_keys=[in_key, distance_key],
                                out_keys=[out_key])
    net = MLP(in_features=in_dim, out_features=1, num_cells=[hidden, hidden], activation_class=nn.Tanh)
    return ValueOperator(net, in_keys=[in_key], out_keys=[out_key])
