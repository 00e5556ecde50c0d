"""The quasimetric's update: a replay buffer of transitions and its loss's optimiser (online and offline).

Each iteration the new transitions' step cost ``qm_cost`` (the measured ``energy`` or the scenario ``cost``,
times ``cost_scale``) is written, the transitions are added to the buffer, and ``updates`` minibatches of it
train the loss (:class:`~quasinav.objectives.QuasimetricCostLoss`, QRL-style, the paper's
:class:`~quasinav.objectives.QuasimetricContrastiveLoss`, or :class:`~quasinav.objectives.SegmentCostLoss`).

The multi-step constraint of the cost loss and the segment loss also read a later state of the same episode,
``("future", "qm_state")``, and the step cost summed up to it, ``("future", target)``
(:func:`~quasinav.agent.segments.future_segments`: :meth:`QuasimetricUpdate.write_segments` writes them into a
collected batch, the offline route check into its own, :mod:`quasinav.validation.route_quality`). A model in the local frame
(:class:`~quasinav.agent.networks.QuasimetricModel`) is trained on pairs taken relative to their first state.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from quasinav.agent.segments import future_segments
from quasinav.objectives import QuasimetricContrastiveLoss, QuasimetricCostLoss, SegmentCostLoss
from quasinav.transforms.quasimetric_state import local_frame

__all__ = ["QuasimetricUpdate", "QM_KEYS", "FUTURE_KEYS"]

QM_KEYS = ["qm_state", "action", ("next", "qm_state"), ("next", "qm_cost"), ("next", "action")]
FUTURE_KEYS = [("future", "qm_state"), ("future", "qm_cost")]


class QuasimetricUpdate:
    """Trains ``model`` (a :class:`~quasinav.agent.networks.QuasimetricModel`), online or on a fixed dataset.

    Args:
        model: the quasimetric (embedding + head; a local-frame model needs ``loss="segment"``).
        loss: ``"cost"``, ``"contrastive"`` or ``"segment"``.
        target: the batch key of the step cost it learns (``"energy"`` or ``"cost"``).
        cost_scale: quasimetric units per ``target`` unit.
        lr, lagrange_lr: Adam learning rates of the loss's primal parameters and of its dual multiplier.
        updates: minibatch updates per iteration; batch_size, buffer_size: the replay buffer's.
        offset, epsilon, init_lagrange, multistep: the cost loss's; margin: the contrastive loss's.
        max_segment: the longest segment (steps) :meth:`write_segments` draws.
    """

    def __init__(self, model, *, loss: str, target: str, cost_scale: float, lr: float, lagrange_lr: float,
                 updates: int, batch_size: int, buffer_size: int, offset: float, epsilon: float, margin: float,
                 init_lagrange: float = 0.01, multistep: bool = False, max_segment: int = 16):
        if model.frame == "local" and loss != "segment":
            raise ValueError(f"a local-frame quasimetric compares no random pairs: it needs loss='segment', "
                             f"not {loss!r}")
        if loss == "cost":
            self.loss = QuasimetricCostLoss(model.embedding, model.head, offset=offset, epsilon=epsilon,
                                            init_lagrange=init_lagrange, multistep=multistep,
                                            epsilon_multistep=epsilon)
            self.loss.set_keys(cost=("next", "qm_cost"), future_observation=FUTURE_KEYS[0], future_cost=FUTURE_KEYS[1])
            self.keys = QM_KEYS + (FUTURE_KEYS if multistep else [])
        elif loss == "contrastive":
            self.loss = QuasimetricContrastiveLoss(model.embedding, model.head, margin=margin, reduction="mean")
            self.keys = QM_KEYS
        elif loss == "segment":
            self.loss = SegmentCostLoss(model.embedding, model.head)
            self.loss.set_keys(future_observation=FUTURE_KEYS[0], future_cost=FUTURE_KEYS[1])
            self.keys = ["qm_state", *FUTURE_KEYS]
        else:
            raise ValueError(f"quasimetric loss must be 'cost', 'contrastive' or 'segment', got {loss!r}")
        self.loss.set_keys(observation="qm_state")
        if loss != "segment":
            self.loss.set_keys(next_observation=("next", "qm_state"))
        self.target, self.cost_scale, self.updates, self.frame = target, cost_scale, updates, model.frame
        self.needs_segments, self.max_segment = FUTURE_KEYS[0] in self.keys, max_segment
        # the cost loss's multiplier gets its own, faster group (QRL: 1e-2), as its docstring asks
        dual = [p for n, p in self.loss.named_parameters() if n == "raw_lagrange"]
        primal = [p for n, p in self.loss.named_parameters() if n != "raw_lagrange"]
        groups = [{"params": primal}] + ([{"params": dual, "lr": lagrange_lr}] if dual else [])
        self.optim = torch.optim.Adam(groups, lr=lr)
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(buffer_size), batch_size=batch_size)

    @classmethod
    def from_config(cls, model, q) -> QuasimetricUpdate:
        """Build from the ``quasimetric`` config node."""
        return cls(model, loss=q.loss, target=q.target, cost_scale=q.cost_scale, lr=q.lr, lagrange_lr=q.lagrange_lr,
                   updates=q.updates_per_iter, batch_size=q.batch_size, buffer_size=q.buffer_size, offset=q.offset,
                   epsilon=q.epsilon, margin=q.margin, max_segment=q.max_segment)

    def write_segments(self, batch: TensorDictBase, mask: torch.Tensor) -> None:
        """``("future", "qm_state")`` and ``("future", target)`` of each step of ``[N, T]`` collected episodes
        (``mask`` marks the real steps, one episode per row), from ``("next", "qm_state")`` and
        ``("next", target)``; segment lengths drawn from torch's global generator."""
        future = future_segments(batch["next", "qm_state"], {self.target: batch["next", self.target]},
                                 (~mask).long(), max_segment=self.max_segment)
        batch["future"] = {"qm_state": future["qm_state"], self.target: future[self.target]}

    def write_step_cost(self, batch: TensorDictBase) -> None:
        """``("next", "qm_cost")`` = the step's ``target`` times ``cost_scale`` (and ``("future", "qm_cost")`` the
        same of ``("future", target)``, where present)."""
        for group in ("next", "future"):
            if (group, self.target) in batch.keys(include_nested=True):
                batch[group, "qm_cost"] = batch[group, self.target].float() * self.cost_scale

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        data = flat.select(*self.keys).clone()
        if self.frame == "local":
            data["future", "qm_state"] = local_frame(data["future", "qm_state"], data["qm_state"])
            data["qm_state"] = local_frame(data["qm_state"], data["qm_state"])
        self.buffer.extend(data)
        for _ in range(self.updates):
            losses = self.loss(self.buffer.sample())
            total = sum(v for k, v in losses.items() if k.startswith("loss_"))
            self.optim.zero_grad()
            total.backward()
            self.optim.step()
        return {f"quasimetric/{k}": v.item() for k, v in losses.items() if v.numel() == 1}

    def state_dict(self) -> dict:
        # only the written part of the buffer (the rest of a lazy storage is uninitialised memory; none before
        # the first update)
        data = self.buffer.storage[: len(self.buffer)].clone() if len(self.buffer) else None
        return {"loss": self.loss.state_dict(), "optim": self.optim.state_dict(),
                "buffer": dict(data=data, writer=self.buffer.writer.state_dict())}

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optim.load_state_dict(state["optim"])
        if state["buffer"]["data"] is not None:
            self.buffer.extend(state["buffer"]["data"])
        self.buffer.writer.load_state_dict(state["buffer"]["writer"])
