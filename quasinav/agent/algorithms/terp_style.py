"""TERP-style baseline (a re-implementation, not TERP's code): DDPG with a CBAM-attention encoder of the elevation
patch and TERP's reward (Weerakoon, Sathyamoorthy, Patel, Manocha, "TERP: Reliable Planning in Uneven Outdoor
Environments using Deep Reinforcement Learning", ICRA 2022).

What it reads (onboard sensing only: no global map, no route, no energy model): ``elevation_patch`` (the
robot-centred, heading-aligned P x P relative heights, in place of TERP's 40 x 40 map at 0.5 m), ``goal_vector``,
and the shared ``policy_input`` = the env's ``observation`` (f(s), velocity, attitude), as every learning method
here; f(s) includes the soil fractions and friction of the patch's central window (the ``class_patch``, a
perfect segmentation), which TERP does not have.

* Networks (:class:`TERPActorNet`, :class:`TERPCriticNet`, each with its own encoder): conv (8) -> CBAM -> conv (4)
  (:class:`~quasinav.agent.attention.AttentionEncoder`), flattened and fused with an MLP of the vector
  [``policy_input``, goal distance, heading error, elevation gradients along the heading], then a head: the actor's
  (v, omega) through tanh (the Tanh-Normal's mean), the critic's Q(s, a).
* Reward (:func:`terp_reward`, written to ``("next", "shaped_reward")``)::

      c * [(6000 dd + 45 (cos^2 roll + cos^2 pitch) - 0.4 |heading error| - 2.2 sum_k w_k |grad_k|) / 5
           + 500 success - 500 (failure or |pitch| or |roll| > 30 deg)]

  with ``dd`` the step's progress to the goal (m), ``w_k = (K - k + 1) / K`` over the K slopes between consecutive
  heading-line samples ahead of the robot (TERP: 20/20 ... 1/20 over 20). TERP's relative weights are kept as
  published; the whole reward, terminal terms included, is multiplied by one constant ``c = algo.terp_reward_scale``
  (0.01): full-speed progress on our 0.1 s step (0.1 m at 1 m/s) then earns 1.2 per step, level ground 0.18 per
  step, and the terminal terms are +-5. "Failure" is any env failure (tip, roll, flip, stuck, off the map);
  gradients are slopes |dz/dx| (TERP's sign is not stated; a signed term would pay for driving downhill).
* Algorithm: DDPG (TERP's), on torchrl's :class:`~torchrl.objectives.DDPGLoss` with target actor and critic
  (Polyak ``algo.target_tau``) and TD(0) targets, on a replay buffer to which each iteration's whole episodes are
  appended (``algo.replay_size`` transitions, ``algo.utd_ratio`` gradient steps per new transition). Exploration is
  the Tanh-Normal's sampling during collection with a fixed pre-tanh std (``algo.exploration_std``), as DDPG's
  fixed action noise; the actor loss uses the deterministic action ``low + (high - low) (tanh(loc) + 1) / 2``,
  which is also what evaluation runs. The learner's shared critic update is skipped (``trains_critics = False``).

Adapted or left out: TERP's planner (a search over the attention-weighted elevation map) is out of scope, so the
policy drives to the goal itself (``algo.route: none``, ``algo.pursuit_prior: false``); TERP has no constraint
(``constrained = False``; its safety lives in the reward). The checkpoint holds the replay buffer's contents, so a
resumed run continues bit for bit.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, ValueOperator
from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import ActorUpdate, require_no_tightening
from quasinav.agent.attention import AttentionEncoder
from quasinav.agent.modules import LeanModule
from quasinav.agent.networks import policy_distribution
from quasinav.costs import Failure

__all__ = ["TERPStyleUpdate", "TERPActorNet", "TERPCriticNet", "heading_gradients", "terp_vector", "terp_reward",
           "TERP_INPUTS"]

TERP_INPUTS = ("goal_vector", "elevation_patch")  # what the networks read besides policy_input
HEADING_BINS = 4  # the heading-line slopes in the network's vector, averaged into this many bins (near to far)
TILT_LIMIT = math.radians(30.0)  # TERP's -500 beyond this |pitch| or |roll|


def heading_gradients(patch: torch.Tensor, spacing: float) -> torch.Tensor:
    """Slopes dz/dx (..., K) between consecutive samples ahead of the robot along its heading, nearest first.

    The heading line is the patch's central column (the mean of the two central ones for an even P); its samples
    ahead are rows ``P // 2 .. P - 1`` (forward offsets > 0, or >= 0 for an odd P), so ``K = P - 1 - P // 2``.
    """
    p = patch.shape[-1]
    line = patch[..., (p - 1) // 2: p // 2 + 1].mean(-1)  # (..., P): heights along the forward axis
    ahead = line[..., p // 2:]
    return (ahead[..., 1:] - ahead[..., :-1]) / spacing


def _goal_terms(goal_vector: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Horizontal goal distance (m) and the signed heading error (rad) of body-frame goal vectors."""
    return goal_vector[..., :2].norm(dim=-1), torch.atan2(goal_vector[..., 1], goal_vector[..., 0])


def terp_vector(goal_vector: torch.Tensor, patch: torch.Tensor, spacing: float) -> torch.Tensor:
    """TERP's extra inputs (..., 2 + HEADING_BINS): goal distance, heading error, heading-line slopes (binned)."""
    distance, heading = _goal_terms(goal_vector)
    slopes = heading_gradients(patch, spacing)
    binned = F.adaptive_avg_pool1d(slopes.reshape(-1, 1, slopes.shape[-1]), HEADING_BINS)
    return torch.cat([distance[..., None], heading[..., None], binned.reshape(*slopes.shape[:-1], HEADING_BINS)], -1)


def terp_reward(goal_vector: torch.Tensor, next_goal_vector: torch.Tensor, next_attitude: torch.Tensor,
                next_patch: torch.Tensor, success: torch.Tensor, failed: torch.Tensor, *, spacing: float,
                scale: float) -> torch.Tensor:
    """TERP's reward (..., 1) of steps s -> s' (see the module docstring); attitude = (roll, pitch, up_z) at s',
    ``success`` / ``failed`` (..., 1) booleans of the step."""
    d0, _ = _goal_terms(goal_vector)
    d1, heading = _goal_terms(next_goal_vector)
    roll, pitch = next_attitude[..., 0], next_attitude[..., 1]
    slopes = heading_gradients(next_patch, spacing).abs()
    k = slopes.shape[-1]
    weights = torch.arange(k, 0, -1, dtype=slopes.dtype, device=slopes.device) / k
    dense = (6000.0 * (d0 - d1) + 45.0 * (roll.cos() ** 2 + pitch.cos() ** 2) - 0.4 * heading.abs()
             - 2.2 * (weights * slopes).sum(-1)) / 5.0
    crash = failed.squeeze(-1) | (roll.abs() > TILT_LIMIT) | (pitch.abs() > TILT_LIMIT)
    terminal = 500.0 * success.squeeze(-1).float() - 500.0 * crash.float()
    return (scale * (dense + terminal)).unsqueeze(-1)


class _TERPBody(nn.Module):
    """Attention features of the patch fused with an MLP of [x, TERP vector, extra], then a head to ``out_dim``."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int, spacing: float, extra_dim: int = 0):
        super().__init__()
        self.in_dim, self.spacing = in_dim, spacing
        self.encoder = AttentionEncoder()
        self.vector = nn.Sequential(nn.Linear(in_dim + 2 + HEADING_BINS + extra_dim, hidden), nn.Tanh())
        self.head = MLP(in_features=self.encoder.out_dim + hidden, out_features=out_dim, num_cells=[hidden, hidden],
                        activation_class=nn.Tanh)

    def body(self, x, goal_vector, patch, *extra) -> torch.Tensor:
        vector = torch.cat([x, terp_vector(goal_vector, patch, self.spacing), *extra], dim=-1)
        return self.head(torch.cat([self.encoder(patch), self.vector(vector)], dim=-1))


class TERPActorNet(_TERPBody):
    """``(loc, scale)`` of the Tanh-Normal over (v, omega): ``loc`` from the network, ``scale`` the fixed
    exploration std (a buffer: DDPG trains the deterministic action only)."""

    def __init__(self, in_dim: int, hidden: int, spacing: float, exploration_std: float, action_dim: int = 2):
        super().__init__(in_dim, hidden, action_dim, spacing)
        self.register_buffer("std", torch.tensor(float(exploration_std)))

    def forward(self, x, goal_vector, patch):
        loc = self.body(x, goal_vector, patch)
        return loc, self.std.expand_as(loc)


class TERPCriticNet(_TERPBody):
    """Q(s, a) (..., 1) with its own encoder; the action joins the vector."""

    def __init__(self, in_dim: int, hidden: int, spacing: float, action_dim: int = 2):
        super().__init__(in_dim, hidden, 1, spacing, extra_dim=action_dim)

    def forward(self, x, goal_vector, patch, action):
        return self.body(x, goal_vector, patch, action)


@register_algorithm("terp_style")
class TERPStyleUpdate(ActorUpdate):
    """DDPG on a replay buffer of every iteration's transitions; owns the Q critic, both optimisers, the target
    networks and the buffer (all in :meth:`state_dict`)."""

    constrained = False
    trains_critics = False
    own_reward = True

    def __init__(self, loss: DDPGLoss, *, actor_lr: float, critic_lr: float, tau: float, replay_size: int,
                 batch_size: int, utd_ratio: float, reward_scale: float, patch_spacing: float):
        super().__init__(loss)
        self.utd_ratio, self.reward_scale, self.patch_spacing = utd_ratio, reward_scale, patch_spacing
        # the loss's parameters are the networks' own (no copies); its buffers (the exploration std) stay fixed
        self.actor_params = [p for p in loss.actor_network_params.values(True, True) if p.requires_grad]
        self.critic_params = [p for p in loss.value_network_params.values(True, True) if p.requires_grad]
        self.actor_optim = torch.optim.Adam(self.actor_params, lr=actor_lr)
        self.critic_optim = torch.optim.Adam(self.critic_params, lr=critic_lr)
        self.target_update = SoftUpdate(loss, tau=tau)
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(replay_size), batch_size=batch_size)

    @classmethod
    def make_actor(cls, in_key, in_dim, low, high, algo, prior_key):
        if prior_key is not None:
            raise ValueError(f"algo.name={algo.name} (TERP) has no pursuit prior: algo.pursuit_prior must be false")
        net = TERPActorNet(in_dim, algo.hidden, algo.terp_patch_spacing, algo.exploration_std)
        module = LeanModule(net, in_keys=[in_key, *TERP_INPUTS], out_keys=["loc", "scale"])
        return policy_distribution(module, low, high)

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> TERPStyleUpdate:
        require_no_tightening(algo.name, tightening)
        if algo.route != "none":
            raise ValueError(f"algo.name={algo.name} drives to the goal itself (TERP's planner is out of scope): "
                             f"algo.route must be none, got {algo.route!r}")
        params = actor.module[0]
        q_net = TERPCriticNet(params.module.in_dim, algo.hidden, algo.terp_patch_spacing)
        q_value = ValueOperator(q_net, in_keys=[*params.in_keys, "action"], out_keys=["state_action_value"])
        loss = DDPGLoss(actor, q_value, delay_actor=True, delay_value=True, loss_function="l2")
        loss.make_value_estimator(ValueEstimators.TD0, gamma=algo.gamma)
        return cls(loss, actor_lr=algo.actor_lr, critic_lr=algo.critic_lr, tau=algo.target_tau,
                   replay_size=algo.replay_size, batch_size=algo.minibatch_size, utd_ratio=algo.utd_ratio,
                   reward_scale=algo.terp_reward_scale, patch_spacing=algo.terp_patch_spacing)

    def write_reward(self, batch: TensorDictBase) -> None:
        nxt = batch["next"]
        batch["next", "shaped_reward"] = terp_reward(
            batch["goal_vector"], nxt["goal_vector"], nxt["attitude"], nxt["elevation_patch"], nxt["success"],
            nxt["failure_reason"] != int(Failure.NONE), spacing=self.patch_spacing, scale=self.reward_scale)

    def estimate_advantages(self, batch: TensorDictBase) -> None:
        """Nothing to do: DDPG's TD(0) targets are computed per replayed minibatch, with the target networks."""

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        self.buffer.extend(flat.select(*self.loss.in_keys, strict=False))
        updates = max(1, round(self.utd_ratio * flat.numel()))
        with set_exploration_type(ExplorationType.DETERMINISTIC):  # the actor loss's mu(s)
            for _ in range(updates):
                losses = self.loss(self.buffer.sample())
                self.actor_optim.zero_grad()
                self.critic_optim.zero_grad()
                (losses["loss_actor"] + losses["loss_value"]).backward()
                torch.nn.utils.clip_grad_norm_(self.actor_params, 1.0)
                torch.nn.utils.clip_grad_norm_(self.critic_params, 1.0)
                self.actor_optim.step()
                self.critic_optim.step()
                self.target_update.step()
        return {"ddpg/loss_actor": losses["loss_actor"].item(), "ddpg/loss_value": losses["loss_value"].item(),
                "ddpg/q_mean": losses["pred_value"].mean().item(), "ddpg/updates": float(updates),
                "ddpg/buffer": float(len(self.buffer))}

    def state_dict(self) -> dict:
        filled = len(self.buffer)
        contents = self.buffer.storage.get(torch.arange(filled)).clone() if filled else None
        return {"loss": self.loss.state_dict(), "actor_optim": self.actor_optim.state_dict(),
                "critic_optim": self.critic_optim.state_dict(),
                "buffer": {"contents": contents, "writer": self.buffer.writer.state_dict()}}

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.buffer.empty()
        if state["buffer"]["contents"] is not None:
            self.buffer.extend(state["buffer"]["contents"])  # storage slots 0..n-1 in their saved order
        self.buffer.writer.load_state_dict(state["buffer"]["writer"])  # the next write's slot
