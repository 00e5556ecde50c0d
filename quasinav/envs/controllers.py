"""`OraclePursuitPolicy`: a scripted pure-pursuit (v, omega) controller that follows oracle routes.

A TensorDict policy for any :class:`~quasinav.envs.base.TerrainNavEnv` backend: it reads only the observed
``pose`` (x, y, z, yaw) and ``goal_vector`` and writes ``action``. Each env follows its own waypoint path
(padded into one ``(N, K, 2)`` tensor, so a step is pure torch for all envs at once): it aims at the path
point ``lookahead`` metres of arc past the nearest waypoint (the observed goal once the path's end is that
close) and turns at ``omega = 2 * speed * alpha / distance`` (pure pursuit for small heading errors alpha),
slowing with ``cos(alpha)`` (turning in place when the target is behind).

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> policy = OraclePursuitPolicy([torch.tensor([[0.0, 0.0], [5.0, 0.0]])], lookahead=1.0, speed=0.8)
    >>> td = TensorDict(pose=torch.tensor([[0.0, 0.5, 0.0, 0.0]]), goal_vector=torch.tensor([[5.0, -0.5, 0.0]]),
    ...                 batch_size=[1])
    >>> v, omega = policy(td)["action"][0].tolist()
    >>> round(v, 3), omega < 0
    (0.796, True)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from quasinav.costs import EnergyConfig
from quasinav.planning import oracle_plan

__all__ = ["OraclePursuitPolicy"]


class OraclePursuitPolicy(TensorDictModuleBase):
    """Pure pursuit along per-env waypoint paths (see the module docstring).

    Args:
        paths: N paths (one per env of a batch ``[N]``), each ``(K_i, 2)`` world (x, y) waypoints from start
            to goal.
        lookahead: metres of arc between the nearest waypoint and the aim point.
        speed: cruise speed (m/s; default the oracle's nominal speed).
        omega_max: yaw-rate bound (rad/s).
    """

    in_keys = ["pose", "goal_vector"]
    out_keys = ["action"]

    def __init__(self, paths: Sequence, lookahead: float = 1.0, speed: float = EnergyConfig().nominal_speed,
                 omega_max: float = 2.0):
        super().__init__()
        if not paths or lookahead <= 0 or speed <= 0 or omega_max <= 0:
            raise ValueError("need paths and positive lookahead, speed and omega_max")
        tensors = [torch.as_tensor(p, dtype=torch.float32).reshape(-1, 2) for p in paths]
        k = max(len(p) for p in tensors)
        padded = torch.stack([torch.cat([p, p[-1:].expand(k - len(p), 2)]) for p in tensors])
        arc = torch.cat([torch.zeros(len(tensors), 1), padded.diff(dim=1).norm(dim=-1).cumsum(1)], dim=1)
        self.register_buffer("paths", padded)  # (N, K, 2)
        self.register_buffer("arc", arc)  # (N, K) arc length at each waypoint
        self.lookahead, self.speed, self.omega_max = lookahead, speed, omega_max

    @classmethod
    def plan(cls, env, td: TensorDictBase, **kwargs) -> OraclePursuitPolicy:
        """Oracle routes (:func:`~quasinav.planning.oracle_plan`, energy objective) for every env of ``env``
        from its reset TensorDict ``td``: from the observed position to the env's goal on the env's map.

        Plans are made once: replan after resets that change start, goal or map.
        """
        cache: dict = {}
        paths = []
        for k, start, goal in zip(env.map_ids.tolist(), td["pose"][:, :2].tolist(), env.goals.tolist()):
            key = (k, *(round(v, 3) for v in (*start, *goal)))
            if key not in cache:
                sc = env.maps.scenarios[k]
                cache[key] = oracle_plan(sc.terrain, start, goal, sc).waypoints
            paths.append(cache[key])
        return cls(paths, **kwargs).to(env.device)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        pose, gv = td["pose"], td["goal_vector"]
        xy, yaw = pose[..., :2], pose[..., 3]
        nearest = (self.paths - xy[:, None]).pow(2).sum(-1).argmin(-1)  # (N,)
        reach = self.arc.gather(1, nearest[:, None]) + self.lookahead
        index = torch.searchsorted(self.arc, reach).clamp(max=self.paths.shape[1] - 1)  # (N, 1)
        aim = self.paths.gather(1, index[..., None].expand(-1, 1, 2))[:, 0]
        c, s = torch.cos(yaw), torch.sin(yaw)
        d = aim - xy
        body = torch.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], dim=-1)
        near_end = (self.arc[:, -1:] < reach).squeeze(-1)
        body = torch.where(near_end[:, None], gv[..., :2], body)
        alpha = torch.atan2(body[:, 1], body[:, 0])
        distance = body.norm(dim=-1).clamp(min=self.lookahead)
        omega = (2 * self.speed * alpha / distance).clamp(-self.omega_max, self.omega_max)
        v = self.speed * torch.cos(alpha).clamp(min=0.0)
        return td.set("action", torch.stack([v, omega], dim=-1))
