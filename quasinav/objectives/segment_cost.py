"""Two-sided fit of a quasimetric to the measured cost of short driven segments (local edge costs)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from quasinav.objectives.quasimetric_cost import _checked_cost
from quasinav.quasimetrics import QuasimetricHead, StateActionEmbedding


class SegmentCostLoss(LossModule):
    r"""Fit ``d(s_t, s_{t+k})`` to the measured cost ``C = sum_{i=t}^{t+k-1} c_i`` of short segments, both ways.

    ``loss_segment = mean (d - C)^2 / max(C, cost_floor)``: a squared error relative to the segment's cost, so
    long and short segments weigh alike. Where :class:`~quasinav.objectives.QuasimetricCostLoss` learns the
    cost-to-go ``D*`` between any two states (a push on random pairs under a one-sided local constraint), this
    loss learns only what a planner's edges need: the cost of moving from ``s`` to a nearby ``s'``. Its fit is
    unbiased where the driven segment is the cheapest way between its ends (straight, short segments at the
    planner's speed); detours and turns in place only raise ``C``.

    It needs no random pairs, so it also fits a quasimetric evaluated in a local frame (each pair's positions
    relative to its first state, :func:`~quasinav.transforms.quasimetric_state.local_frame`), where distances
    between pairs of different frames mean nothing.

    Args:
        embedding: a :class:`StateActionEmbedding` (``embed_state(obs)`` is ``psi``).
        head: the quasimetric head.

    Keyword Args:
        cost_floor: the smallest cost a squared error is divided by (cost units, > 0).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from quasinav.objectives import SegmentCostLoss
        >>> from quasinav.quasimetrics import IQEHead, StateActionEmbedding
        >>> _ = torch.manual_seed(0)
        >>> data = TensorDict({"observation": torch.randn(8, 3),
        ...                    "future": {"observation": torch.randn(8, 3), "cost": torch.rand(8, 1)}}, [8])
        >>> loss = SegmentCostLoss(StateActionEmbedding(3, 2, 16, hidden=(32,)), IQEHead(16, components=4))
        >>> out = loss(data)
        >>> sorted(out.keys())
        ['dist_segment', 'loss_segment', 'segment_ratio_p10', 'segment_ratio_p90']
        >>> out["loss_segment"].backward()
    """

    @dataclass
    class _AcceptedKeys:
        """Tensordict keys read by the loss.

        Attributes:
            observation: the segment's first state ``s_t``.
            future_observation: its last state ``s_{t+k}``.
            future_cost: its measured cost ``sum_{i=t}^{t+k-1} c_i`` (non-negative).
        """

        observation: NestedKey = "observation"
        future_observation: NestedKey = ("future", "observation")
        future_cost: NestedKey = ("future", "cost")

    default_keys = _AcceptedKeys

    def __init__(self, embedding: StateActionEmbedding, head: QuasimetricHead, *, cost_floor: float = 0.5) -> None:
        super().__init__()
        if not cost_floor > 0:
            raise ValueError(f"cost_floor must be positive, got {cost_floor!r}")
        self.embedding, self.head, self.cost_floor = embedding, head, float(cost_floor)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        return [keys.observation, keys.future_observation, keys.future_cost]

    @property
    def out_keys(self) -> list[str]:
        return ["loss_segment", "dist_segment", "segment_ratio_p10", "segment_ratio_p90"]

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        td = tensordict.reshape(-1)
        cost = _checked_cost(td[keys.future_cost], td.shape[0], "future_cost")
        d = self.head(self.embedding.embed_state(td[keys.observation]),
                      self.embedding.embed_state(td[keys.future_observation]))
        out = {"loss_segment": ((d - cost).pow(2) / cost.clamp_min(self.cost_floor)).mean()}
        with torch.no_grad():
            ratio = d / cost.clamp_min(self.cost_floor)
            out.update(dist_segment=d.mean(), segment_ratio_p10=ratio.quantile(0.1),
                       segment_ratio_p90=ratio.quantile(0.9))
        return TensorDict(out, batch_size=[])
