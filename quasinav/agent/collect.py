"""Collect one whole episode per env: the on-policy batch of one iteration.

Every env runs from its reset until its first ``done``; envs that finish early keep stepping (so the batch
stays rectangular) but those steps are masked out. Collecting whole, freshly seeded episodes per
iteration is what makes training resumable bit for bit: nothing carries over between iterations.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

__all__ = ["collect_episodes"]


@torch.no_grad()
def collect_episodes(env, policy, max_steps: int, on_reset=None) -> tuple[TensorDictBase, torch.Tensor]:
    """Roll ``policy`` in ``env`` until every env is done once (or ``max_steps``).

    Returns the ``[N, T]`` batch (root keys and ``("next", ...)``, as ``env.rollout`` gives it) and the
    ``[N, T]`` bool mask of the steps that belong to each env's first episode. ``on_reset(env)`` runs right
    after the reset (the learner plans its routes there). Actions are sampled
    (``ExplorationType.RANDOM``): torchrl's probabilistic actors act deterministically by default.
    """
    td = env.reset()
    if on_reset is not None:
        on_reset(env)
    n = env.batch_size[0]
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    steps, masks = [], []
    with set_exploration_type(ExplorationType.RANDOM):
        for _ in range(max_steps):
            td = env.step(policy(td))
            steps.append(td.clone())
            masks.append(alive.clone())
            alive &= ~td.get(("next", "done")).reshape(n)
            if not alive.any():
                break
            td = step_mdp(td)
    return torch.stack(steps, dim=1), torch.stack(masks, dim=1)
