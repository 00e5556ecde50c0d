"""The GANav-inspired class-cost map: navigability levels priced per metre, edge costs on the planner's graph."""

import numpy as np
import pytest

from quasinav.planning.class_cost import LEVEL_COST, NAVIGABILITY, class_cost_per_metre, class_edge_costs
from quasinav.terrain import SOIL_NAMES, TerrainMap, soil_index


def test_every_soil_has_a_level_and_rougher_levels_cost_more():
    assert set(NAVIGABILITY) == set(SOIL_NAMES)
    assert LEVEL_COST["smooth"] < LEVEL_COST["rough"] < LEVEL_COST["bumpy"]
    with pytest.raises(ValueError, match="soil classes must lie in"):
        class_cost_per_metre(np.array([len(SOIL_NAMES)]))


def test_edge_cost_is_length_times_the_mean_of_its_end_cells():
    classes = np.full((4, 4), soil_index("asphalt"))
    classes[2:] = soil_index("mud")  # x >= 0.5 m is mud (origin at sample 0, 0.5 m cells)
    terrain = TerrainMap(np.zeros((4, 4)), classes, 0.5, origin=(0.0, 0.0))
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5]])
    src, dst = np.array([0, 1, 2, 3]), np.array([1, 2, 3, 2])
    costs = class_edge_costs(terrain, xy, src, dst)
    np.testing.assert_allclose(costs, [0.5 * 1.0, 0.5 * (1.0 + 4.0) / 2, 0.5 * 4.0, 0.5 * 4.0])
