"""Analytic test scenarios (planes, ramps, class patches) for both backends' tests and calibration.

Example:
    >>> import math
    >>> sc = plane_scenario(gradient=(math.tan(math.radians(15)), 0.0), soil="grass")
    >>> round(math.degrees(float(sc.terrain.slope.mean())), 3)
    15.0
"""

from __future__ import annotations

import numpy as np

from quasinav.terrain.map import TerrainMap
from quasinav.terrain.scenarios import Scenario, ScenarioParams
from quasinav.terrain.soils import soil_index

__all__ = ["plane_scenario"]


def plane_scenario(
    gradient: tuple[float, float] = (0.0, 0.0),
    soil: str = "asphalt",
    *,
    kind: str = "undulating",
    size: int = 64,
    resolution: float = 0.25,
    start: tuple[float, float] = (-4.0, 0.0),
    goal: tuple[float, float] = (5.0, 0.0),
    classes: np.ndarray | None = None,
    obstacles: np.ndarray | None = None,
    margin: float = 1.0,
    goal_radius: float = 0.5,
    grain: float | None = None,
) -> Scenario:
    """A plane ``z = gx * x + gy * y`` (lifted to min 0) of one ``soil`` (or a ``classes`` grid), centred on (0, 0).

    ``kind`` picks the scenario cost; ``obstacles`` are (x, y, radius) rows; ``grain`` (rad) is a uniform
    direction of easy travel (directional terrain).
    """
    c = (np.arange(size) - (size - 1) / 2) * resolution
    x, y = np.meshgrid(c, c, indexing="ij")
    heights = gradient[0] * x + gradient[1] * y
    grid = np.full((size, size), soil_index(soil), np.uint8) if classes is None else classes
    terrain = TerrainMap(heights - heights.min(), grid, resolution,
                         obstacles=np.zeros((0, 3), np.float32) if obstacles is None else obstacles)
    params = ScenarioParams(size=size, resolution=resolution, margin=margin, goal_radius=goal_radius)
    grain_field = None if grain is None else np.full((size, size), grain, np.float32)
    return Scenario(kind, 0, terrain, tuple(start), tuple(goal), params, grain_field)
