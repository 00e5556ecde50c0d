"""Cost-grounded quasimetric loss (QRL-style, with measured non-negative costs)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torch import nn

from quasinav.objectives.quasimetric_base import QuasimetricLossBase
from quasinav.quasimetrics import QuasimetricHead, StateActionEmbedding

__all__ = ["QuasimetricCostLoss"]


def cost_loss_calibration(step_cost: torch.Tensor, step_length: torch.Tensor, pair_distance: torch.Tensor, *,
                          epsilon_fraction: float = 0.05, offset_quantile: float = 0.95) -> dict[str, float]:
    """Settings of :class:`QuasimetricCostLoss` from statistics of the training transitions (any cost units).

    * ``cost_scale`` = 1 / the median cost of a step that moved: in the loss's units a typical step costs 1;
    * ``epsilon`` = ``epsilon_fraction``: the tolerated RMS overshoot of ``d(s, s')`` over ``c`` is that fraction
      of a typical step (a fixed epsilon in J-scaled units can exceed a whole step, which lets ``d`` overshoot
      the cost-to-go severalfold after many steps);
    * ``offset`` = the ``offset_quantile`` of ``pair_distance`` (m, between random pairs of the data) times the
      median cost per metre: above most straight-line costs of random pairs, as QRL asks of it;
    * ``init_lagrange`` = 1: the push pulls each pair with a force of at most 1, so the constraint starts level
      with it rather than a hundred times weaker.

    Example:
        >>> cal = cost_loss_calibration(torch.full((4,), 8.0), torch.full((4,), 0.08), torch.tensor([10.0, 10.0]))
        >>> cal["cost_scale"], cal["offset"]  # 8 J a step is 1; 10 m at 100 J/m is 1000 J
        (0.125, 125.0)
    """
    moved = step_length > 0.5 * step_length.median()
    if not moved.any() or not (step_cost[moved] > 0).any():
        raise ValueError("cannot calibrate the cost loss: no transition moved or none cost anything")
    scale = 1.0 / float(step_cost[moved].median())
    per_metre = float((step_cost[moved] / step_length[moved]).median())
    offset = float(torch.quantile(pair_distance.float(), offset_quantile)) * per_metre * scale
    return dict(cost_scale=scale, epsilon=float(epsilon_fraction), offset=offset, init_lagrange=1.0)


def _checked_cost(cost: torch.Tensor, batch: int, name: str) -> torch.Tensor:
    """Flatten a per-transition cost to ``(batch,)``; raise on negatives or a bad shape."""
    if cost.numel() != batch:
        raise ValueError(
            f"{name} must hold one value per transition ({batch}), got shape {tuple(cost.shape)}"
        )
    cost = cost.reshape(batch)
    if not torch.isfinite(cost).all():
        raise ValueError(f"{name} must be finite, got {cost[~torch.isfinite(cost)][0].item()}")
    if (cost < 0).any():
        raise ValueError(f"{name} must be non-negative, got {cost.min().item()}")
    return cost


class QuasimetricCostLoss(QuasimetricLossBase):
    r"""Cost-grounded quasimetric loss (QRL, Wang et al., ICML 2023, arXiv:2304.01203).

    Learns ``d(s, g) ~ D*(s, g)``, the minimal total cost from ``s`` to ``g``, from measured
    transition costs ``c_t >= 0`` (a dedicated ``cost`` key, never a reward sign):

    ``max_d E_{s, g} -softplus(offset - d(s, g); beta)``  (spread random pairs)
    ``s.t. E relu(d(s_t, s_{t+1}) - c_t)^2 <= epsilon^2``  (local constraint)

    with ``d = head(psi(s), psi(g))`` and goals ``g`` drawn from the batch's next observations.
    By the triangle inequality the local constraint bounds ``d`` by the cost of every observed
    path, and the spread term pushes it up to that bound. The constraint is handled by a
    Lagrange multiplier ``lambda = softplus(raw_lagrange)`` in the OGBench form, so that
    summing the ``loss_*`` keys gives primal descent and dual ascent in one backward pass:

    * ``loss_push = mean softplus(offset - d(s, g); beta)``,
    * ``loss_constraint = sum_k sg(lambda_k) g_k`` with ``g_k`` = violation - epsilon_k^2,
    * ``loss_lagrange = -sum_k lambda_k sg(g_k)`` (only ``raw_lagrange`` gets its gradient,
      which raises ``lambda_k`` while ``g_k > 0`` and lowers it otherwise; give
      ``raw_lagrange`` its own optimiser parameter group, QRL uses lr 1e-2),
    * ``loss_dynamics`` (``dynamics_coeff > 0``): the latent dynamics term
      ``d(T(psi(s), a), psi(s'))`` in both directions, squared.

    ``multistep=True`` adds the constraint ``relu(d(s_t, s_{t+k}) - C_{t:t+k})^2 <= eps_k^2``
    on a future observation and its cumulative cost (keys ``future_observation`` and
    ``future_cost``): implied by the local one through the triangle inequality, but it
    speeds up propagation and bounds slack accumulation.

    ``epsilon`` is a tolerance, not a guarantee: expect ``d`` slightly above ``c`` on edges;
    calibrate before using ``d`` as an A* heuristic
    (:func:`quasinav.planning.quasimetric_astar.calibration_factor`).

    Args:
        embedding: a :class:`StateActionEmbedding` (``embed_state(obs)`` is ``psi``;
            ``transition(z, a)`` is used by the dynamics term).
        head: the quasimetric head.

    Keyword Args:
        epsilon: tolerance of the local constraint (cost units).
        offset: softplus offset, above most ``D*`` of the sampled pairs (cost units).
        beta: softplus sharpness.
        init_lagrange: initial multiplier(s).
        negatives: ``"shift"`` (random other sample) or ``"roll"`` (next sample) as goals.
        multistep: add the multi-step constraint.
        epsilon_multistep: its tolerance.
        dynamics_coeff: weight of the latent dynamics term (0 disables it).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from quasinav.objectives import QuasimetricCostLoss
        >>> from quasinav.quasimetrics import IQEHead, StateActionEmbedding
        >>> _ = torch.manual_seed(0)
        >>> data = TensorDict({
        ...     "observation": torch.randn(32, 3), "action": torch.randn(32, 2),
        ...     "next": {"observation": torch.randn(32, 3), "cost": torch.rand(32, 1)},
        ... }, batch_size=[32])
        >>> buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(32), batch_size=8)
        >>> _ = buffer.extend(data)
        >>> loss = QuasimetricCostLoss(
        ...     StateActionEmbedding(3, 2, 16, hidden=(32,)), IQEHead(16, components=4),
        ...     offset=5.0, dynamics_coeff=0.1)
        >>> out = loss(buffer.sample())
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_constraint', 'loss_dynamics', 'loss_lagrange', 'loss_push']
        >>> sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        >>> loss.raw_lagrange.grad.shape
        torch.Size([1])
        >>> data["next", "cost"][0] = -1.0
        >>> loss(data)
        Traceback (most recent call last):
        ...
        ValueError: cost must be non-negative, got -1.0
    """

    @dataclass
    class _AcceptedKeys:
        """Tensordict keys read by the loss.

        Attributes:
            observation: observation ``s_t``.
            action: action ``a_t`` (read only by the dynamics term).
            next_observation: ``s_{t+1}``.
            cost: non-negative cost ``c_t`` of the transition ``s_t -> s_{t+1}``.
            future_observation: ``s_{t+k}`` (multi-step constraint only).
            future_cost: ``sum_{i=t}^{t+k-1} c_i`` (multi-step constraint only).
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        next_observation: NestedKey = ("next", "observation")
        cost: NestedKey = ("next", "cost")
        future_observation: NestedKey = ("future", "observation")
        future_cost: NestedKey = ("future", "cost")

    default_keys = _AcceptedKeys

    def __init__(
        self,
        embedding: StateActionEmbedding,
        head: QuasimetricHead,
        *,
        epsilon: float = 0.25,
        offset: float = 15.0,
        beta: float = 0.1,
        init_lagrange: float = 0.01,
        negatives: Literal["shift", "roll"] = "shift",
        multistep: bool = False,
        epsilon_multistep: float = 0.25,
        dynamics_coeff: float = 0.0,
    ) -> None:
        super().__init__(embedding, head, negatives=negatives, dynamics_coeff=dynamics_coeff, epsilon=epsilon,
                         offset=offset, beta=beta, init_lagrange=init_lagrange, epsilon_multistep=epsilon_multistep)
        self.offset, self.beta = float(offset), float(beta)
        self.multistep = bool(multistep)
        epsilons = [epsilon, epsilon_multistep] if self.multistep else [epsilon]
        self.register_buffer("epsilon", torch.tensor(epsilons))
        raw = math.log(math.expm1(init_lagrange))  # softplus^-1
        self.raw_lagrange = nn.Parameter(torch.full((len(epsilons),), raw))

    @property
    def lagrange_multiplier(self) -> torch.Tensor:
        """``lambda = softplus(raw_lagrange)``, one per constraint (local, then multi-step)."""
        return F.softplus(self.raw_lagrange)

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        in_keys = [keys.observation, keys.next_observation, keys.cost]
        if self.dynamics_coeff > 0:
            in_keys.append(keys.action)
        if self.multistep:
            in_keys += [keys.future_observation, keys.future_cost]
        return in_keys

    @property
    def out_keys(self) -> list[str]:
        keys = self.loss_keys("loss_push", "loss_constraint", "loss_lagrange")
        keys += [
            "lagrange_multiplier",
            "violation",
            "max_edge_ratio",
            "dist_edge",
            "dist_random",
            "push_saturated_fraction",
            "random_asymmetry",
        ]
        if self.multistep:
            keys += ["lagrange_multiplier_multistep", "violation_multistep"]
        return keys

    @staticmethod
    def _violation(d: torch.Tensor, cost: torch.Tensor) -> torch.Tensor:
        return torch.relu(d - cost).pow(2).mean()

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        td = tensordict.reshape(-1)
        batch = td.shape[0]
        cost = _checked_cost(td[keys.cost], batch, "cost")
        z = self.embedding.embed_state(td[keys.observation])
        z_next = self.embedding.embed_state(td[keys.next_observation])
        goal = z_next[self.random_pairs(batch, z.device)]
        d_edge = self.head(z, z_next)
        d_random = self.head(z, goal)
        violations = [self._violation(d_edge, cost)]
        if self.multistep:
            future_cost = _checked_cost(td[keys.future_cost], batch, "future_cost")
            z_future = self.embedding.embed_state(td[keys.future_observation])
            violations.append(self._violation(self.head(z, z_future), future_cost))
        constraint = torch.stack(violations) - self.epsilon.pow(2)
        lagrange = self.lagrange_multiplier
        out = {
            "loss_push": F.softplus(self.offset - d_random, beta=self.beta).mean(),
            "loss_constraint": (lagrange.detach() * constraint).sum(),
            "loss_lagrange": -(lagrange * constraint.detach()).sum(),
        }
        if self.dynamics_coeff > 0:
            out["loss_dynamics"] = self.dynamics_loss(self.embedding.transition(z, td[keys.action]), z_next)
        with torch.no_grad():
            positive = cost > 0
            ratio = (d_edge[positive] / cost[positive]).max() if positive.any() else d_edge.new_zeros(())
            out.update(
                lagrange_multiplier=lagrange[0].detach(),
                violation=violations[0].detach(),
                max_edge_ratio=ratio,
                dist_edge=d_edge.mean(),
                dist_random=d_random.mean(),
                push_saturated_fraction=(d_random > self.offset).float().mean(),
                random_asymmetry=(d_random - self.head(goal, z)).abs().mean(),
            )
            if self.multistep:
                out["lagrange_multiplier_multistep"] = lagrange[1].detach()
                out["violation_multistep"] = violations[1].detach()
        return TensorDict(out, batch_size=[])
