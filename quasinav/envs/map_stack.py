"""`MapStack`: the scenarios' terrain fields as ``(K, Nx, Ny)`` torch tensors, queried per env by map index.

Every query gathers from the flattened stack with per-point map indices (never a per-env map copy), so
one call serves N envs spread over K maps. Heights use the foundation's exact PyBullet triangle rule
(:func:`quasinav.terrain.height_at_torch`); per-cell fields use the nearest sample, like
:meth:`TerrainMap.sample`.

Example:
    >>> import torch
    >>> from quasinav.terrain import make_scenario
    >>> stack = MapStack([make_scenario("hill", seed=0, size=32)])
    >>> xy, ids = torch.zeros(3, 2), torch.zeros(3, dtype=torch.long)
    >>> stack.height(xy, ids).shape
    torch.Size([3])
    >>> cells = stack.index(xy, ids)  # one lookup, several fields
    >>> stack.cell("friction", index=cells).shape, stack.cell("classes", index=cells).dtype
    (torch.Size([3]), torch.int64)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from quasinav.terrain import Scenario, height_at_torch

__all__ = ["MapStack"]

_CELL_FIELDS = ("classes", "slope", "friction", "rolling_resistance", "nominal_speed", "obstacle_mask")


class MapStack:
    """The per-cell fields of K scenarios (same kind, shape, resolution and origin) as torch tensors."""

    def __init__(self, scenarios: Sequence[Scenario], device: torch.device | str = "cpu"):
        if not scenarios:
            raise ValueError("need at least one scenario")
        first = scenarios[0].terrain
        for sc in scenarios:
            t = sc.terrain
            if sc.name != scenarios[0].name:
                raise ValueError(f"all scenarios must share one kind, got {sc.name!r} and {scenarios[0].name!r}")
            if (sc.cost_config, sc.safety) != (scenarios[0].cost_config, scenarios[0].safety):
                raise ValueError(f"all scenarios must share cost and safety configs; seed {sc.seed} differs")
            if (t.shape, t.resolution, t.origin) != (first.shape, first.resolution, first.origin):
                raise ValueError(
                    f"all maps must share shape, resolution and origin, got {t.shape}, {t.resolution}, {t.origin} "
                    f"and {first.shape}, {first.resolution}, {first.origin}"
                )
        self.scenarios = list(scenarios)
        self.kind = scenarios[0].name
        self.shape = first.shape
        self.resolution = first.resolution
        self.origin = first.origin
        self.device = torch.device(device)

        def stack(get, dtype=torch.float32):
            return torch.as_tensor(np.stack([get(sc) for sc in scenarios]), dtype=dtype, device=self.device)

        self.heights = stack(lambda sc: sc.terrain.heights)
        self.fields = {name: stack(lambda sc, n=name: getattr(sc.terrain, n)) for name in _CELL_FIELDS}
        self.fields["classes"] = self.fields["classes"].long()
        self.has_grain = any(sc.grain is not None for sc in scenarios)
        self.fields["grain"] = stack(lambda sc: np.zeros(first.shape) if sc.grain is None else sc.grain)
        x_min, x_max, y_min, y_max = first.extent
        self.extent = (x_min, x_max, y_min, y_max)
        self._cache = {}

    def __len__(self) -> int:
        return len(self.scenarios)

    def height(self, xy: torch.Tensor, map_ids: torch.Tensor) -> torch.Tensor:
        """Exact ground height at world points ``xy[..., 2]``; ``map_ids`` has ``xy``'s leading shape."""
        return height_at_torch(self.heights, xy[..., 0], xy[..., 1], self.resolution, self.origin, map_ids)

    def index(self, xy: torch.Tensor, map_ids: torch.Tensor) -> torch.Tensor:
        """Flat index into the stacked per-cell fields of the nearest samples of world points (clipped to the map)."""
        (nx, ny), dev = self.shape, xy.device
        origin, first, last, strides = self._constants(("grid", xy.dtype, dev), lambda: (
            torch.tensor(self.origin, dtype=xy.dtype, device=dev), torch.zeros(2, dtype=torch.long, device=dev),
            torch.tensor([nx - 1, ny - 1], device=dev), torch.tensor([ny, 1], device=dev)))
        ij = torch.clamp(torch.round((xy - origin) / self.resolution).long(), first, last)
        return map_ids.long() * (nx * ny) + (ij * strides).sum(-1)

    def _constants(self, key: tuple, make):
        """``make()``, built once per ``key``: the tensors of Python constants that the queries apply as one op
        over both coordinates (a batch of a few points pays per op, not per point)."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def cell(self, name: str, xy: torch.Tensor | None = None, map_ids: torch.Tensor | None = None,
             index: torch.Tensor | None = None) -> torch.Tensor:
        """Nearest-sample value of per-cell field ``name`` (see ``fields``) at world points, clipped to the map.

        Pass ``index`` (from :meth:`index`) instead of ``xy``, ``map_ids`` to reuse one lookup for several fields.
        """
        if index is None:
            if xy is None or map_ids is None:
                raise ValueError(f"cell({name!r}) needs world points xy and their map_ids, or an index")
            index = self.index(xy, map_ids)
        return torch.take(self.fields[name], index)

    def effective_crr(self, xy: torch.Tensor, heading: torch.Tensor, map_ids: torch.Tensor,
                      index: torch.Tensor | None = None) -> torch.Tensor:
        """Torch twin of :meth:`Scenario.effective_crr`: Crr(s), times f_direction on grained maps."""
        index = self.index(xy, map_ids) if index is None else index
        crr = self.cell("rolling_resistance", index=index)
        if not self.has_grain:
            return crr
        return crr * self.scenarios[0].costs.direction_factor(heading, self.cell("grain", index=index))

    def inside(self, xy: torch.Tensor, margin: float) -> torch.Tensor:
        """Whether world points lie ``margin`` m or more inside the sample grid (torch ``TerrainMap.in_bounds``)."""
        x_min, x_max, y_min, y_max = self.extent
        lo, hi = self._constants(("inside", margin, xy.dtype, xy.device), lambda: torch.tensor(
            [[x_min + margin, y_min + margin], [x_max - margin, y_max - margin]], dtype=xy.dtype, device=xy.device))
        return ((xy >= lo) & (xy <= hi)).all(-1)
