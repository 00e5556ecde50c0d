"""Asymmetric-cost grid worlds with exact shortest-path costs, to validate quasimetrics.

:class:`GridWorld` (directed costs, exact ``D*``), the fields of :data:`FIELDS`,
random-walk data, training of the quasimetric losses and comparisons with ``D*``.
"""

from quasinav.validation.gridworld.fields import FIELDS, mud_field, one_way_field, slope_field, vortex_field
from quasinav.validation.gridworld.metrics import (
    compare_with_ground_truth,
    greedy_rollouts,
    potential_fit_r2,
    triangle_violation,
)
from quasinav.validation.gridworld.rollouts import move_actions, random_walks
from quasinav.validation.gridworld.scenarios import SCENARIOS, scenario_world
from quasinav.validation.gridworld.training import GridTrainConfig, distance_table, train_quasimetric
from quasinav.validation.gridworld.validation import PRESETS, planner_metrics, validate, world_summary
from quasinav.validation.gridworld.world import GridWorld

__all__ = [
    "FIELDS",
    "GridWorld",
    "PRESETS",
    "SCENARIOS",
    "GridTrainConfig",
    "compare_with_ground_truth",
    "distance_table",
    "greedy_rollouts",
    "move_actions",
    "mud_field",
    "one_way_field",
    "planner_metrics",
    "potential_fit_r2",
    "random_walks",
    "scenario_world",
    "slope_field",
    "train_quasimetric",
    "triangle_violation",
    "validate",
    "vortex_field",
    "world_summary",
]
