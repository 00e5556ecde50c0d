"""Train a quasimetric on grid-world random walks and read off its all-pairs table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.objectives import LossModule

from quasinav.validation.gridworld.rollouts import random_walks
from quasinav.validation.gridworld.world import GridWorld
from quasinav.objectives import QuasimetricContrastiveLoss, QuasimetricCostLoss
from quasinav.quasimetrics import StateActionEmbedding, make_head

@dataclass(frozen=True)
class GridTrainConfig:
    """Training setup for one (loss, head) pair on one world.

    ``offset`` of the cost loss is ``offset_scale * mean observed cost * 2 sqrt(N)`` (about
    the step diameter of a square grid of N states): data and map size only, never D*.
    """

    loss: Literal["cost", "paper"] = "cost"
    head: str = "asym_norm"
    steps: int = 1500
    batch_size: int = 256
    dim: int = 64
    components: int = 8
    hidden: tuple[int, ...] = (256, 256)
    lr: float = 2e-3
    lagrange_lr: float = 0.1
    epsilon: float = 0.05
    beta: float = 0.1
    offset_scale: float = 1.0
    margin: float = 10.0
    dynamics_coeff: float = 0.0
    trajectories: int = 300
    length: int = 60
    seed: int = 0


def make_loss(config: GridTrainConfig, world: GridWorld, data) -> LossModule:
    """The loss module of ``config`` for one-hot observations of ``world``."""
    num_actions = data["action"].shape[-1]
    embedding = StateActionEmbedding(
        world.num_states, num_actions, config.dim, hidden=config.hidden
    )
    head = make_head(config.head, config.dim, config.components)
    if config.loss == "paper":
        return QuasimetricContrastiveLoss(
            embedding, head, margin=config.margin, reduction="mean",
            dynamics_coeff=config.dynamics_coeff,
        )
    if config.loss == "cost":
        diameter = 2.0 * np.sqrt(world.num_states)
        offset = config.offset_scale * float(data["next", "cost"].mean()) * diameter
        return QuasimetricCostLoss(
            embedding, head, epsilon=config.epsilon, offset=offset, beta=config.beta,
            dynamics_coeff=config.dynamics_coeff,
        )
    raise ValueError(f"loss must be 'cost' or 'paper', got {config.loss!r}")


def train_quasimetric(world: GridWorld, config: GridTrainConfig) -> tuple[LossModule, np.ndarray]:
    """Train on random walks of ``world``; return the loss module and the table ``d(psi(i), psi(j))``.

    Deterministic for a given ``config.seed`` (single-threaded torch).
    """
    torch.manual_seed(config.seed)
    data = random_walks(world, config.trajectories, config.length, seed=config.seed)
    loss = make_loss(config, world, data)
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(data.shape[0]), batch_size=config.batch_size
    )
    buffer.extend(data)
    lagrange = [p for n, p in loss.named_parameters() if n == "raw_lagrange"]
    others = [p for n, p in loss.named_parameters() if n != "raw_lagrange"]
    optim = torch.optim.Adam(
        [{"params": others, "lr": config.lr}, {"params": lagrange, "lr": config.lagrange_lr}]
    )
    for _ in range(config.steps):
        out = loss(buffer.sample())
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        optim.zero_grad()
        total.backward()
        optim.step()
    return loss, distance_table(loss, world)


@torch.no_grad()
def distance_table(loss: LossModule, world: GridWorld) -> np.ndarray:
    """All-pairs ``d(psi(i), psi(j))`` of the trained state embedding, float64."""
    z = loss.embedding.embed_state(torch.eye(world.num_states))
    return loss.head.pairwise(z, z).double().numpy()
