"""Terrain: heightfield maps with soil classes, derived fields and the seeded scenarios."""

from quasinav.terrain.analytic import plane_scenario
from quasinav.terrain.map import TerrainMap, height_at_torch, triangle_height
from quasinav.terrain.scenarios import SCENARIO_NAMES, Scenario, ScenarioParams, make_scenario
from quasinav.terrain.soils import SOIL_NAMES, SOILS, Soil, soil_index, soil_table

__all__ = [
    "plane_scenario",
    "TerrainMap",
    "height_at_torch",
    "triangle_height",
    "SCENARIO_NAMES",
    "Scenario",
    "ScenarioParams",
    "make_scenario",
    "SOIL_NAMES",
    "SOILS",
    "Soil",
    "soil_index",
    "soil_table",
]
