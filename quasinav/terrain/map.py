"""`TerrainMap`: a heightfield with soil classes and obstacles, plus its derived fields.

Conventions (identical to PyBullet's ``GEOM_HEIGHTFIELD``, checked with ``rayTest`` in ``tests/test_env_specs.py``):

* ``heights[i, j]`` is the height (m) of the sample at ``x = origin[0] + i * resolution`` and
  ``y = origin[1] + j * resolution``; ``i`` runs along x. The default origin centres the map on (0, 0),
  exactly where PyBullet puts a heightfield body at the world origin.
* Between samples the surface is the two-triangle interpolant that splits every quad along the
  (i+1, j)-(i, j+1) diagonal -- the surface the wheels touch in PyBullet, not a bilinear patch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import torch
from scipy import ndimage

from quasinav.terrain.soils import SOILS, soil_table

__all__ = ["TerrainMap", "triangle_height", "height_at_torch"]


def triangle_height(h00, h10, h01, h11, fu, fv):
    """Exact PyBullet heightfield interpolant inside one quad (numpy arrays or torch tensors).

    ``fu, fv`` in [0, 1] are the fractional positions along x and y; ``hIJ`` are the corner heights.

    >>> float(triangle_height(0.0, 1.0, 2.0, 3.0, 0.25, 0.25))
    0.75
    """
    lower = h00 + (h10 - h00) * fu + (h01 - h00) * fv
    upper = h11 + (h01 - h11) * (1 - fu) + (h10 - h11) * (1 - fv)
    where = torch.where if isinstance(fu, torch.Tensor) else np.where
    return where(fu + fv <= 1, lower, upper)


def height_at_torch(
    heights: torch.Tensor,
    x: torch.Tensor,
    y: torch.Tensor,
    resolution: float,
    origin: tuple[float, float],
    map_index: torch.Tensor | None = None,
) -> torch.Tensor:
    """Batched exact height query on one map ``(Nx, Ny)`` or a stack of maps ``(K, Nx, Ny)``.

    ``map_index`` (same leading shape as ``x``) picks each query's map from the stack; it is gathered
    from the flattened stack, never by copying whole maps per query. Points outside the map are clamped
    to its border.
    """
    if heights.dim() == 2:
        heights = heights.unsqueeze(0)
    k, nx, ny = heights.shape
    if map_index is None:
        map_index = torch.zeros_like(x, dtype=torch.long)
    u = ((x - origin[0]) / resolution).clamp(0, nx - 1 - 1e-6)
    v = ((y - origin[1]) / resolution).clamp(0, ny - 1 - 1e-6)
    i, j = u.floor().long().clamp(max=nx - 2), v.floor().long().clamp(max=ny - 2)  # float32 u can round to nx - 1
    fu, fv = u - i, v - j
    flat = heights.reshape(-1)
    base = map_index.long() * (nx * ny) + i * ny + j
    h00, h10, h01, h11 = flat[base], flat[base + ny], flat[base + 1], flat[base + ny + 1]
    return triangle_height(h00, h10, h01, h11, fu, fv)


def _odd_reflect_filter(values: np.ndarray, size: int) -> np.ndarray:
    """Box mean with odd-reflection padding, so linear surfaces pass through unchanged, edges included."""
    pad = size // 2
    padded = np.pad(values, pad, mode="reflect", reflect_type="odd")
    return ndimage.uniform_filter(padded, size=size, mode="nearest")[pad:-pad, pad:-pad]


@dataclass(frozen=True, eq=False)
class TerrainMap:
    """A heightfield with per-cell soil classes and circular obstacles.

    Args:
        heights: ``(Nx, Ny)`` heights in metres (stored as float32).
        classes: ``(Nx, Ny)`` soil-class indices into :data:`quasinav.terrain.SOILS` (uint8).
        resolution: cell size in metres (> 0).
        origin: world (x, y) of sample ``[0, 0]``; ``None`` centres the map on (0, 0).
        obstacles: ``(K, 3)`` rows of (x, y, radius) in metres: static obstacles (rocks, trees).

    Example:
        >>> import numpy as np
        >>> xs = np.arange(5) * 0.5
        >>> plane = TerrainMap(np.tile(0.1 * xs[:, None], (1, 4)), np.zeros((5, 4)), 0.5, origin=(0.0, 0.0))
        >>> round(float(plane.height_at(1.3, 0.7)), 6)
        0.13
        >>> bool(np.allclose(plane.gradient[..., 0], 0.1))
        True
    """

    heights: np.ndarray
    classes: np.ndarray
    resolution: float
    origin: tuple[float, float] | None = None
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    roughness_window: int = 5
    density_radius: float = 1.5

    def __post_init__(self):
        heights = np.asarray(self.heights, dtype=np.float32)
        classes = np.asarray(self.classes)
        if heights.ndim != 2 or min(heights.shape) < 2:
            raise ValueError(f"heights must be a 2-D array of at least 2x2 samples, got shape {heights.shape}")
        if classes.shape != heights.shape:
            raise ValueError(f"classes shape {classes.shape} != heights shape {heights.shape}")
        if not np.isfinite(heights).all():
            raise ValueError("heights contain NaN or inf")
        if classes.min() < 0 or classes.max() >= len(SOILS):
            raise ValueError(f"classes must lie in [0, {len(SOILS) - 1}], got [{classes.min()}, {classes.max()}]")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"resolution must be a positive number of metres, got {self.resolution}")
        obstacles = np.asarray(self.obstacles, dtype=np.float32).reshape(-1, 3)
        if (obstacles[:, 2] <= 0).any():
            raise ValueError("obstacle radii must be positive")
        origin = self.origin
        if origin is None:
            origin = tuple(-(n - 1) / 2 * self.resolution for n in heights.shape)
        object.__setattr__(self, "heights", heights)
        object.__setattr__(self, "classes", classes.astype(np.uint8))
        object.__setattr__(self, "origin", (float(origin[0]), float(origin[1])))
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "resolution", float(self.resolution))

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the sample grid in metres."""
        (nx, ny), (x0, y0), r = self.shape, self.origin, self.resolution
        return x0, x0 + (nx - 1) * r, y0, y0 + (ny - 1) * r

    @property
    def center(self) -> tuple[float, float]:
        x_min, x_max, y_min, y_max = self.extent
        return (x_min + x_max) / 2, (y_min + y_max) / 2

    def xy_of(self, i, j) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of cell indices."""
        return self.origin[0] + np.asarray(i) * self.resolution, self.origin[1] + np.asarray(j) * self.resolution

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Nearest sample indices of world points, clipped to the map."""
        i = np.rint((np.asarray(x) - self.origin[0]) / self.resolution).astype(np.int64)
        j = np.rint((np.asarray(y) - self.origin[1]) / self.resolution).astype(np.int64)
        return np.clip(i, 0, self.shape[0] - 1), np.clip(j, 0, self.shape[1] - 1)

    def in_bounds(self, x, y, margin: float = 0.0) -> np.ndarray:
        """Whether world points lie at least ``margin`` metres inside the sample grid."""
        x_min, x_max, y_min, y_max = self.extent
        x, y = np.asarray(x), np.asarray(y)
        return (x >= x_min + margin) & (x <= x_max - margin) & (y >= y_min + margin) & (y <= y_max - margin)

    def height_at(self, x, y) -> np.ndarray:
        """Exact surface height at world points (PyBullet's triangle rule); clamped at the border."""
        nx, ny = self.shape
        u = np.clip((np.asarray(x, np.float64) - self.origin[0]) / self.resolution, 0, nx - 1 - 1e-9)
        v = np.clip((np.asarray(y, np.float64) - self.origin[1]) / self.resolution, 0, ny - 1 - 1e-9)
        i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
        h = self.heights
        return triangle_height(h[i, j], h[i + 1, j], h[i, j + 1], h[i + 1, j + 1], u - i, v - j)

    def sample(self, values: np.ndarray, x, y) -> np.ndarray:
        """Nearest-cell lookup of a per-cell field (e.g. ``friction``) at world points."""
        return values[self.cell_of(x, y)]

    # ------------------------------------------------------------------ derived fields
    @cached_property
    def gradient(self) -> np.ndarray:
        """``(Nx, Ny, 2)`` height gradient (dz/dx, dz/dy), central differences (one-sided at borders)."""
        gx, gy = np.gradient(self.heights.astype(np.float64), self.resolution)
        return np.stack([gx, gy], axis=-1).astype(np.float32)

    @cached_property
    def normal(self) -> np.ndarray:
        """``(Nx, Ny, 3)`` unit upward surface normal."""
        g = self.gradient.astype(np.float64)
        n = np.concatenate([-g, np.ones(g.shape[:-1] + (1,))], axis=-1)
        return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)

    @cached_property
    def slope(self) -> np.ndarray:
        """``(Nx, Ny)`` slope angle in radians (steepest descent)."""
        return np.arctan(np.linalg.norm(self.gradient, axis=-1)).astype(np.float32)

    @cached_property
    def roughness(self) -> np.ndarray:
        """``(Nx, Ny)`` local RMS (m) of the high-passed height: zero on any plane."""
        w = self.roughness_window
        high = self.heights.astype(np.float64) - _odd_reflect_filter(self.heights.astype(np.float64), w)
        return np.sqrt(np.maximum(_odd_reflect_filter(high**2, w), 0.0)).astype(np.float32)

    @cached_property
    def friction(self) -> np.ndarray:
        """``(Nx, Ny)`` lateral tyre-ground friction coefficient mu of each cell's soil."""
        return soil_table("mu")[self.classes]

    @cached_property
    def rolling_resistance(self) -> np.ndarray:
        """``(Nx, Ny)`` rolling-resistance coefficient Crr of each cell's soil."""
        return soil_table("crr")[self.classes]

    @cached_property
    def nominal_speed(self) -> np.ndarray:
        """``(Nx, Ny)`` nominal speed v(s) (m/s) of each cell's soil."""
        return soil_table("nominal_speed")[self.classes]

    @cached_property
    def obstacle_mask(self) -> np.ndarray:
        """``(Nx, Ny)`` bool: cells whose sample point lies inside an obstacle."""
        return self.obstacle_clearance_mask(0.0)

    def obstacle_clearance_mask(self, clearance: float) -> np.ndarray:
        """``(Nx, Ny)`` bool: cells whose sample point lies within ``clearance`` metres of an obstacle (its
        radius grown by ``clearance``): where the centre of a robot of half-width ``clearance`` cannot go.

        Example:
            >>> t = TerrainMap(np.zeros((9, 9)), np.zeros((9, 9), int), 0.5, obstacles=np.array([[0.0, 0.0, 0.4]]))
            >>> int(t.obstacle_clearance_mask(0.0).sum()), int(t.obstacle_clearance_mask(0.6).sum())
            (1, 13)
        """
        if not clearance >= 0:
            raise ValueError(f"clearance must be >= 0, got {clearance}")
        xs, ys = self.xy_of(np.arange(self.shape[0]), np.arange(self.shape[1]))
        mask = np.zeros(self.shape, dtype=bool)
        for ox, oy, rad in self.obstacles:
            mask |= (xs[:, None] - ox) ** 2 + (ys[None, :] - oy) ** 2 <= (rad + clearance) ** 2
        return mask

    @cached_property
    def obstacle_density(self) -> np.ndarray:
        """``(Nx, Ny)`` fraction of obstacle cells within a square of half-width ``density_radius``."""
        size = 2 * int(round(self.density_radius / self.resolution)) + 1
        return ndimage.uniform_filter(self.obstacle_mask.astype(np.float64), size=size, mode="constant").astype(
            np.float32
        )
