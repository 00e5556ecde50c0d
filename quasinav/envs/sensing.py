"""Egocentric sensing: a robot-centred, heading-aligned patch of the map, as if from a LiDAR elevation map.

Patch layout: ``patch[..., a, b]`` is the sample at body-frame offset ``(forward, left) = (u[a], u[b])``
with ``u = (arange(P) - (P - 1) / 2) * spacing``; the robot sits at the patch centre.

Example:
    >>> import torch
    >>> from quasinav.envs.map_stack import MapStack
    >>> from quasinav.terrain import make_scenario
    >>> stack = MapStack([make_scenario("hill", seed=0, size=32)])
    >>> patch = EgocentricPatch(size=8, spacing=0.25)
    >>> out = patch.sample(stack, torch.zeros(2, 2), torch.zeros(2), torch.zeros(2, dtype=torch.long))
    >>> out["elevation_patch"].shape, out["class_patch"].dtype
    (torch.Size([2, 8, 8]), torch.int64)
"""

from __future__ import annotations

import torch

from quasinav.envs.map_stack import MapStack

__all__ = ["EgocentricPatch", "PATCH_KEYS"]

PATCH_KEYS = ("elevation_patch", "class_patch", "obstacle_patch")


class EgocentricPatch:
    """Samples the elevation (relative to the ground under the robot), soil class and obstacle mask."""

    def __init__(self, size: int, spacing: float, device: torch.device | str = "cpu"):
        if size < 3 or not spacing > 0:
            raise ValueError(f"need patch size >= 3 and spacing > 0, got size={size}, spacing={spacing}")
        self.size, self.spacing = size, spacing
        u = (torch.arange(size, dtype=torch.float32, device=device) - (size - 1) / 2) * spacing
        fwd, left = torch.meshgrid(u, u, indexing="ij")
        self._forward, self._left = fwd.reshape(-1), left.reshape(-1)
        self.offsets = torch.stack([self._forward, self._left], dim=-1)  # (P*P, 2) body frame

    def points(self, xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """World coordinates ``(N, P*P, 2)`` of the patch samples of robots at ``xy (N, 2)`` with ``yaw (N,)``."""
        c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        a, b = self._forward, self._left
        return torch.stack([xy[:, :1] + c * a - s * b, xy[:, 1:] + s * a + c * b], dim=-1)

    def sample(self, stack: MapStack, xy: torch.Tensor, yaw: torch.Tensor, map_ids: torch.Tensor,
               ground: torch.Tensor | None = None) -> dict:
        """The three patches ``(N, P, P)``: elevation (m, float32), class (int64), obstacle (0/1 float32).

        ``ground`` (N,) is the ground height under the robots, if already known.
        """
        pts = self.points(xy, yaw)
        ids = map_ids[:, None].expand(pts.shape[:-1])
        ground = stack.height(xy, map_ids) if ground is None else ground
        return self.read(stack, stack.height(pts, ids) - ground[:, None], stack.index(pts, ids))

    def read(self, stack: MapStack, elevation: torch.Tensor, index: torch.Tensor) -> dict:
        """The patches from lookups already made at :meth:`points`: relative heights and cell indices (N, P*P).

        Lets a caller fold the patch's map queries into one query with its other points.
        """
        shape = (elevation.shape[0], self.size, self.size)
        return {
            "elevation_patch": elevation.reshape(shape),
            "class_patch": stack.cell("classes", index=index).reshape(shape),
            "obstacle_patch": stack.cell("obstacle_mask", index=index).reshape(shape),
        }
