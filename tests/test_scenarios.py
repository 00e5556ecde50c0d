"""Scenario generators: determinism, layout, safety and the routing gap the issue asks for."""

import numpy as np
import pytest

from quasinav.planning import oracle_plan, straight_line_cost
from quasinav.terrain import SCENARIO_NAMES, make_scenario


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_deterministic_per_seed_and_different_across_seeds(name):
    a, b, c = make_scenario(name, 4), make_scenario(name, 4), make_scenario(name, 5)
    np.testing.assert_array_equal(a.terrain.heights, b.terrain.heights)
    np.testing.assert_array_equal(a.terrain.classes, b.terrain.classes)
    assert a.start == b.start and a.goal == b.goal
    assert not np.array_equal(a.terrain.heights, c.terrain.heights)


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_start_and_goal_free_and_inside(name):
    for seed in range(5):
        sc = make_scenario(name, seed)
        for p in (sc.start, sc.goal):
            assert sc.terrain.in_bounds(*p, margin=sc.params.margin)
            assert sc.free_mask[sc.terrain.cell_of(*p)]
        rng = np.random.default_rng(seed)
        s, g = sc.sample_start_goal(rng)
        assert np.hypot(g[0] - s[0], g[1] - s[1]) >= 15.0
        assert sc.free_mask[sc.terrain.cell_of(*s)] and sc.free_mask[sc.terrain.cell_of(*g)]


def test_hill_crest_partly_unsafe_and_start_goal_at_different_heights():
    for seed in range(5):
        sc = make_scenario("hill", seed)
        t = sc.terrain
        unsafe = t.slope > sc.safety.unsafe_slope
        assert 0.0 < unsafe.mean() < 0.4
        assert abs(float(t.height_at(*sc.goal) - t.height_at(*sc.start))) > 0.3


def test_directional_grain_opposes_route_in_band_only():
    sc = make_scenario("directional", 0)
    cy = sc.start[1]  # the band is centred on the start-goal line
    inside = sc.terrain.sample(sc.grain, 0.0, cy)
    outside = sc.terrain.sample(sc.grain, 0.0, cy + 10.0)
    assert abs(abs(inside) - np.pi) < 0.3 and abs(outside) < 0.3
    crr_forward = sc.effective_crr(0.0, cy, 0.0)
    crr_back = sc.effective_crr(0.0, cy, np.pi)
    assert crr_forward > crr_back


@pytest.mark.parametrize("name", ["hill", "directional"])
def test_straight_route_costs_at_least_ten_percent_more_than_oracle(name):
    ratios = []
    for seed in range(5):
        sc = make_scenario(name, seed)
        plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        ratios.append(straight_line_cost(sc.terrain, sc.start, sc.goal, sc) / plan.energy)
    assert np.median(ratios) >= 1.10


def test_bad_scenario_arguments_raise():
    with pytest.raises(ValueError, match="unknown scenario 'mars'"):
        make_scenario("mars")
    with pytest.raises(ValueError, match=r"unknown scenario parameter\(s\) \['hil_height'\]"):
        make_scenario("hill", hil_height=3.0)
    with pytest.raises(ValueError, match="size"):
        make_scenario("hill", size=4)
