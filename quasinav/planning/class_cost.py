"""The GANav-inspired class-cost map: ground-truth terrain classes, grouped into navigability levels, priced by a
fixed table. It is *not* GANav (Guan et al., 2022): GANav's contribution is the segmentation network that
predicts the groups from images, and our simulator has no realistic images, so this baseline reads the *perfect*
segmentation (the map's soil classes, a privilege) and tests only the idea of planning on a navigability-group
cost map.

GANav groups RUGD's classes into navigability levels (smooth, rough, bumpy, forbidden, obstacle); the mapping of
our five soils onto those levels and the cost per level below are ours (GANav gives levels, not costs):

============  ===========  ===================
soil          level        cost per metre
============  ===========  ===================
asphalt       smooth       1
gravel        rough        2
grass         rough        2
sand          bumpy        4
mud           bumpy        4
============  ===========  ===================

Obstacles and the hard slope / pitch / roll limits are removed by the planner's safe graph
(:func:`~quasinav.planning.build_cost_graph`), as for every graph planner here.

Example:
    >>> import numpy as np
    >>> from quasinav.terrain import soil_index
    >>> class_cost_per_metre(np.array([soil_index("asphalt"), soil_index("mud")])).tolist()
    [1.0, 4.0]
"""

from __future__ import annotations

import numpy as np

from quasinav.terrain.soils import SOIL_NAMES

__all__ = ["NAVIGABILITY", "LEVEL_COST", "class_cost_per_metre", "class_edge_costs"]

NAVIGABILITY = {"asphalt": "smooth", "gravel": "rough", "grass": "rough", "sand": "bumpy", "mud": "bumpy"}
LEVEL_COST = {"smooth": 1.0, "rough": 2.0, "bumpy": 4.0}
_COST_OF_CLASS = np.array([LEVEL_COST[NAVIGABILITY[name]] for name in SOIL_NAMES])


def class_cost_per_metre(classes: np.ndarray) -> np.ndarray:
    """The cost per metre of each soil-class index in ``classes`` (same shape)."""
    classes = np.asarray(classes)
    if classes.size and (classes.min() < 0 or classes.max() >= len(SOIL_NAMES)):
        raise ValueError(f"soil classes must lie in [0, {len(SOIL_NAMES) - 1}], got [{classes.min()}, {classes.max()}]")
    return _COST_OF_CLASS[classes]


def class_edge_costs(terrain, xy: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Cost of each directed edge ``xy[src] -> xy[dst]``: its length times the mean of its two end cells' costs
    per metre (symmetric: a class map carries no direction)."""
    cost = class_cost_per_metre(terrain.sample(terrain.classes, xy[:, 0], xy[:, 1]).astype(int))
    length = np.linalg.norm(xy[dst] - xy[src], axis=-1)
    return length * 0.5 * (cost[src] + cost[dst])
