"""Grid-world validation of the quasimetric losses and heads against exact D* (slow).

The presets are
``quasinav.validation.gridworld.PRESETS``. ``scripts/validate_quasimetric.py`` prints the full table.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from quasinav.validation.gridworld import FIELDS, PRESETS, train_quasimetric, validate, world_summary


@cache
def _result(field: str, preset: str) -> dict[str, float]:
    return validate(FIELDS[field](10), preset)


@pytest.mark.slow
def test_cost_loss_recovers_slope_field():
    r = _result("slope", "cost/asym_norm")
    assert r["spearman"] >= 0.95
    assert r["asym_corr"] >= 0.9
    assert r["greedy_success"] >= 0.95


@pytest.mark.slow
def test_cost_loss_beats_paper_loss_on_mud_field():
    assert world_summary(FIELDS["mud"](10))["spearman_dstar_steps"] < 0.7
    cost, paper = _result("mud", "cost/asym_norm"), _result("mud", "paper/asym_norm")
    assert cost["spearman"] - paper["spearman"] >= 0.2
    # the paper loss learns step counts, not costs
    assert paper["spearman_steps"] > paper["spearman"]


@pytest.mark.slow
def test_vortex_field_needs_iqe():
    iqe, asym = _result("vortex", "cost/iqe"), _result("vortex", "cost/asym_norm")
    assert iqe["asym_corr"] >= 0.7
    # d_H's asymmetry is a potential difference; the vortex's is rotational (expected failure)
    assert abs(asym["asym_corr"]) <= 0.2
    assert asym["potential_r2"] >= 0.999
    assert iqe["potential_r2"] <= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("field,preset", [("slope", "cost/asym_norm"), ("vortex", "cost/iqe"), ("vortex", "cost/asym_norm")])
def test_calibrated_astar_is_optimal_and_expands_less(field, preset):
    r = _result(field, preset)
    assert r["astar_optimal"] == 1.0
    assert r["astar_expansion_ratio"] < 1.0


@pytest.mark.slow
def test_learned_weight_planning_on_slope_field():
    assert _result("slope", "cost/asym_norm")["learned_graph_cost_ratio"] <= 1.05


def test_training_is_deterministic_for_a_seed():
    world = FIELDS["slope"](5)
    config = replace(PRESETS["cost/iqe"], steps=5, batch_size=32, dim=16, components=4, hidden=(16,), trajectories=10, length=6)
    _, a = train_quasimetric(world, config)
    _, b = train_quasimetric(world, config)
    _, c = train_quasimetric(world, replace(config, seed=1))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


if __name__ == "__main__":
    pytest.main([__file__])
