"""Random-walk transition data on a :class:`GridWorld`, as a TorchRL-style TensorDict."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from quasinav.validation.gridworld.world import GridWorld


def move_actions(world: GridWorld) -> tuple[np.ndarray, int]:
    """Discrete action id of every edge (its rounded displacement) and the number of ids."""
    src, dst, _ = world.edges
    moves = np.round(world.xy[dst] - world.xy[src], 6)
    _, action = np.unique(moves, axis=0, return_inverse=True)
    return action.reshape(-1), int(action.max()) + 1


def random_walks(world: GridWorld, trajectories: int, length: int, seed: int) -> TensorDict:
    """Uniform random walks from uniform starts, flattened to ``trajectories * (length - 1)``.

    Entries: ``observation`` (one-hot state), ``action`` (one-hot move), ``state``; under
    ``"next"``: ``observation``, ``action`` (the move taken at the next state), ``cost`` and
    ``state``. The walk picks an outgoing edge uniformly at every step.

    Examples:
        >>> from quasinav.validation.gridworld import FIELDS
        >>> data = random_walks(FIELDS["slope"](4), trajectories=3, length=5, seed=0)
        >>> data.batch_size, data["observation"].shape, data["next", "cost"].shape
        (torch.Size([12]), torch.Size([12, 16]), torch.Size([12]))
    """
    if length < 2:
        raise ValueError(f"length must be at least 2 (pairs of consecutive moves), got {length}")
    rng = np.random.default_rng(seed)
    indptr = world.costs.indptr
    src, dst, cost = world.edges  # CSR order: the edges of state s are indptr[s]:indptr[s+1]
    action, num_actions = move_actions(world)
    degree = np.diff(indptr)
    if (degree == 0).any():
        raise ValueError(f"{world.name}: state {int(np.argmin(degree))} has no outgoing move")
    states = rng.integers(world.num_states, size=trajectories)
    edges = []
    for _ in range(length):
        e = indptr[states] + rng.integers(degree[states])
        edges.append(e)
        states = dst[e]
    edges = np.stack(edges, 1)  # (trajectories, length)
    first, second = edges[:, :-1].reshape(-1), edges[:, 1:].reshape(-1)
    eye_s = torch.eye(world.num_states)
    eye_a = torch.eye(num_actions)
    return TensorDict(
        {
            "state": torch.as_tensor(src[first]),
            "observation": eye_s[src[first]],
            "action": eye_a[action[first]],
            "next": {
                "state": torch.as_tensor(dst[first]),
                "observation": eye_s[dst[first]],
                "action": eye_a[action[second]],
                "cost": torch.as_tensor(cost[first], dtype=torch.float32),
            },
        },
        batch_size=[len(first)],
    )
