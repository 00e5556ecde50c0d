"""Sim-to-sim comparison: the same scripted episodes on two backends, reduced to per-episode metrics.

Example:
    >>> from quasinav.envs.controllers import OraclePursuitPolicy
    >>> from quasinav.envs.twin import TwinTerrainEnv
    >>> from quasinav.terrain import make_scenario
    >>> env = TwinTerrainEnv(make_scenario("directional", seed=0, size=48, start_goal_offset=3.0), num_envs=2)
    >>> td = env.reset()
    >>> m = scripted_episode_metrics(env, OraclePursuitPolicy.plan(env, td), td)
    >>> sorted(m), m["success"].tolist()
    (['energy', 'failure_reason', 'steps', 'success', 'unsafe_steps'], [True, True])
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

__all__ = ["scripted_episode_metrics"]


def scripted_episode_metrics(env, policy, td: TensorDictBase | None = None) -> dict[str, torch.Tensor]:
    """Run every env's current episode to its end under ``policy``; per-env ``(N,)`` metrics (cpu).

    ``success`` (bool), ``failure_reason`` (:class:`~quasinav.costs.Failure` code), ``steps``,
    ``energy`` (J, summed) and ``unsafe_steps`` (steps flagged ``unsafe``: the safety violations).
    ``td`` is the reset TensorDict (default: ``env.reset()``).
    """
    td = env.reset() if td is None else td
    n, dev = env.batch_size[0], env.device
    active = torch.ones(n, dtype=torch.bool, device=dev)
    out = {
        "success": torch.zeros(n, dtype=torch.bool, device=dev),
        "failure_reason": torch.zeros(n, dtype=torch.long, device=dev),
        "steps": torch.zeros(n, dtype=torch.long, device=dev),
        "energy": torch.zeros(n, device=dev),
        "unsafe_steps": torch.zeros(n, dtype=torch.long, device=dev),
    }
    while active.any():
        nxt = env.step(policy(td))["next"]
        done = nxt["done"][:, 0]
        out["steps"] += active.long()
        out["energy"] += nxt["energy"][:, 0] * active
        out["unsafe_steps"] += (nxt["unsafe"][:, 0] > 0).long() * active
        out["success"] |= nxt["success"][:, 0] & active
        out["failure_reason"] = torch.where(active & done, nxt["failure_reason"][:, 0], out["failure_reason"])
        active &= ~done
        td = nxt
    return {k: v.cpu() for k, v in out.items()}
