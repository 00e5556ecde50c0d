"""Collect one whole episode per env: the on-policy batch of one iteration.

Every env runs from its reset until its first ``done``; envs that finish early keep stepping (so the batch
stays rectangular) but those steps are masked out. Collecting whole, freshly seeded episodes per
iteration is what makes training resumable bit for bit: nothing carries over between iterations.

Steps are stored as they come, without a copy (as ``EnvBase.rollout`` does): the env, its transforms and the
acting modules write new tensors at every step and never modify one in place. Keys in ``drop`` (e.g. the raw
sensing patches, :data:`~quasinav.envs.sensing.PATCH_KEYS`, which the feature transforms have summarised and
the learner never reads) are left out of the batch, at ``s`` and ``s'``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["collect_episodes", "derived_seed"]


def derived_seed(seed: int, index: int) -> int:
    """A 31-bit seed for item ``index`` (a training iteration, a held-out episode) of a run seeded ``seed``:
    the same in every run, and independent across indices.

    Example:
        >>> derived_seed(12345, 0) == derived_seed(12345, 0) != derived_seed(12345, 1)
        True
    """
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] & 0x7FFFFFFF)


@torch.no_grad()
def collect_episodes(env, policy, max_steps: int, on_reset=None,
                     drop: Sequence[str] = ()) -> tuple[TensorDictBase, torch.Tensor]:
    """Roll ``policy`` in ``env`` until every env is done once (or ``max_steps``).

    Returns the ``[N, T]`` batch (root keys and ``("next", ...)``, as ``env.rollout`` gives it, less the keys
    in ``drop``) and the ``[N, T]`` bool mask of the steps that belong to each env's first episode.
    ``on_reset(env)`` runs right after the reset (the learner plans its routes there). Actions are sampled
    (``ExplorationType.RANDOM``): torchrl's probabilistic actors act deterministically by default.
    """
    td = env.reset()
    if on_reset is not None:
        on_reset(env)
    n = env.batch_size[0]
    dropped = [*drop, *(("next", key) for key in drop)]
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    steps, masks = [], []
    with set_exploration_type(ExplorationType.RANDOM):
        for _ in range(max_steps):
            td = env.step(policy(td))
            steps.append(td.exclude(*dropped) if dropped else td)
            masks.append(alive)
            alive = alive & ~td.get(("next", "done")).reshape(n)
            if not alive.any():
                break
            td = env.step_mdp(td)
    return torch.stack(steps, dim=1), torch.stack(masks, dim=1)
