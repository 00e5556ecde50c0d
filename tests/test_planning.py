"""Oracle planner: against a brute-force Dijkstra, asymmetry, straight-line bound, errors."""

import dataclasses
import math

import numpy as np
import pytest

from quasinav.costs import EnergyModel
from quasinav.planning import (
    NoPathError,
    build_cost_graph,
    margin_plan,
    oracle_plan,
    path_cost,
    path_energy,
    straight_line_cost,
    with_margin,
)
from quasinav.terrain import TerrainMap, make_scenario, plane_scenario
from reference_checks import heap_dijkstra


def _brute_force_edges(sc):
    """Edge list built cell by cell, from scalar calls of the energy model and the removal rules."""
    t, safety, model = sc.terrain, sc.safety, EnergyModel()
    nx, ny = t.shape
    xs, ys = t.xy_of(np.arange(t.shape[0]), np.arange(t.shape[1]))
    half_width = 0.670 / 2  # the Husky's overall width: its centre keeps this far from every rock

    def clear(i, j):
        return all(math.hypot(xs[i] - ox, ys[j] - oy) > r + half_width for ox, oy, r in t.obstacles)

    safe = lambda i, j: t.slope[i, j] <= math.radians(safety.unsafe_slope_deg) and clear(i, j)  # noqa: E731
    offsets = [(a, b) for a in range(-2, 3) for b in range(-2, 3) if (a, b) != (0, 0) and {abs(a), abs(b)} != {2}
               and not (abs(a) == 2 and b == 0) and not (a == 0 and abs(b) == 2)]
    assert len(offsets) == 16
    edges = {}
    for i in range(nx):
        for j in range(ny):
            for di, dj in offsets:
                a, b = i + di, j + dj
                if not (0 <= a < nx and 0 <= b < ny) or not (safe(i, j) and safe(a, b)):
                    continue
                if abs(di) + abs(dj) == 3:
                    mids = [(i + int(math.copysign(1, di)), j + int(math.copysign(1, dj)))]
                    mids.append((i + (int(math.copysign(1, di)) if abs(di) == 2 else 0),
                                 j + (int(math.copysign(1, dj)) if abs(dj) == 2 else 0)))
                    if not all(safe(*m) for m in mids):
                        continue
                dd = t.resolution * math.hypot(di, dj)
                dz = float(t.heights[a, b]) - float(t.heights[i, j])
                g = 0.5 * (t.gradient[i, j].astype(float) + t.gradient[a, b].astype(float))
                ux, uy = di / math.hypot(di, dj), dj / math.hypot(di, dj)
                if abs(dz) / dd > math.tan(math.radians(safety.unsafe_pitch_deg)):
                    continue
                if abs(-uy * g[0] + ux * g[1]) > math.tan(math.radians(safety.unsafe_roll_deg)):
                    continue
                crr = 0.5 * (float(t.rolling_resistance[i, j]) + float(t.rolling_resistance[a, b]))
                edges[(i * ny + j, a * ny + b)] = float(model.segment_energy(dd, dz, crr))
    return edges


@pytest.mark.parametrize("name", ["undulating", "hill"])
def test_graph_and_oracle_match_brute_force_dijkstra(name):
    sc = make_scenario(name, seed=5, size=20, resolution=1.0, n_rocks=3, hill_sigma=3.0, hill_height=3.0)
    edges = _brute_force_edges(sc)
    graph = build_cost_graph(sc)
    coo = graph.matrix.tocoo()
    ours = {(int(u), int(v)): float(w) for u, v, w in zip(coo.row, coo.col, coo.data)}
    assert ours.keys() == edges.keys()
    np.testing.assert_allclose([ours[k] for k in edges], list(edges.values()), rtol=1e-9)
    n = graph.shape[0] * graph.shape[1]
    source = int(np.flatnonzero(graph.safe)[0])
    reference = heap_dijkstra(edges, n, source)
    from scipy.sparse import csgraph

    got = csgraph.dijkstra(graph.matrix, indices=source)
    np.testing.assert_allclose(got, reference, rtol=1e-9)


@pytest.mark.parametrize("name", ["undulating", "hill", "directional"])
def test_oracle_no_worse_than_straight_line(name):
    for seed in range(3):
        sc = make_scenario(name, seed)
        plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        assert plan.energy <= straight_line_cost(sc.terrain, sc.start, sc.goal, sc)
        assert plan.waypoints[0] == pytest.approx(sc.start, abs=sc.terrain.resolution)
        assert plan.waypoints[-1] == pytest.approx(sc.goal, abs=sc.terrain.resolution)
        # the integrated energy of the route agrees with the graph's sum of edge energies
        assert plan.energy == pytest.approx(plan.cost, rel=0.05)


@pytest.mark.parametrize("name", ["hill", "directional"])
def test_oracle_costs_are_asymmetric(name):
    sc = make_scenario(name, seed=0)
    there = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
    back = oracle_plan(sc.terrain, sc.goal, sc.start, sc)
    assert abs(there.cost - back.cost) / min(there.cost, back.cost) > 0.02


def test_oracle_avoids_unsafe_cells_and_is_deterministic():
    sc = make_scenario("hill", seed=1)
    plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
    assert sc.free_mask[plan.cells[:, 0], plan.cells[:, 1]].all()
    sc2 = make_scenario("hill", seed=1)
    plan2 = oracle_plan(sc2.terrain, sc2.start, sc2.goal, sc2)
    np.testing.assert_array_equal(plan.cells, plan2.cells)
    assert plan.cost == plan2.cost


def test_scenario_objective_is_the_hill_cost_of_each_edge_and_ignores_length_unlike_energy():
    """On a grass plane rising 0.2 m per metre along x, C_hill = kappa * |dz| (f_terrain = 1 on grass)."""
    sc = plane_scenario(gradient=(0.2, 0.0), soil="grass", kind="hill", size=24, start=(-2.375, -1.875),
                        goal=(2.625, 1.125))
    kappa_up, kappa_down = sc.costs.config.kappa_up, sc.costs.config.kappa_down
    graph = build_cost_graph(sc, objective="scenario").matrix.tocoo()
    dz = 0.2 * (sc.terrain.xy_of(graph.col // 24, 0)[0] - sc.terrain.xy_of(graph.row // 24, 0)[0])
    expected = np.maximum(np.where(dz > 0, kappa_up, kappa_down) * np.abs(dz), 1e-9)  # a level move costs nothing
    np.testing.assert_allclose(graph.data, expected, rtol=1e-5, atol=1e-9)
    # every route that never descends costs kappa_up * rise (1 m), whatever its length; energy pays for length
    there = oracle_plan(sc.terrain, sc.start, sc.goal, sc, objective="scenario")
    back = oracle_plan(sc.terrain, sc.goal, sc.start, sc, objective="scenario")
    assert there.cost == pytest.approx(kappa_up * 1.0, rel=1e-5)
    assert back.cost == pytest.approx(kappa_down * 1.0, rel=1e-5)
    shortest = oracle_plan(sc.terrain, sc.start, sc.goal, sc).waypoints
    detour = [sc.start, (sc.start[0], sc.goal[1]), sc.goal]  # 3 m level, then 5 m up: 8 m instead of 5.8 m
    assert path_cost(sc, shortest) == pytest.approx(there.cost, rel=1e-5)
    assert path_cost(sc, detour) == pytest.approx(there.cost, rel=1e-5)
    assert path_energy(sc, detour) > path_energy(sc, shortest)
    real = build_cost_graph(make_scenario("hill", seed=2), objective="scenario")
    assert (real.matrix.data > 0).all() and np.isfinite(real.matrix.data).all()


def test_path_energy_on_level_ground_is_length_times_the_energy_per_metre(level_energy_per_metre):
    sc = plane_scenario(soil="asphalt")  # Crr 0.015; the maps hold it in float32
    assert path_energy(sc, [[-5, 1], [0, 1]]) == pytest.approx(5 * level_energy_per_metre(0.015), rel=1e-6)
    assert path_energy(sc, [[-5, 1], [0, 1], [3, 5]]) == pytest.approx(10 * level_energy_per_metre(0.015), rel=1e-6)


def test_oracle_errors_are_clear():
    sc = make_scenario("hill", seed=0)
    with pytest.raises(ValueError, match="outside the map"):
        oracle_plan(sc.terrain, (100.0, 0.0), sc.goal, sc)
    crest = np.unravel_index(np.argmax(sc.terrain.slope), sc.terrain.shape)
    with pytest.raises(ValueError, match="unsafe"):
        oracle_plan(sc.terrain, tuple(float(v) for v in sc.terrain.xy_of(*crest)), sc.goal, sc)
    with pytest.raises(ValueError, match="objective"):
        build_cost_graph(sc, objective="time")
    with pytest.raises(ValueError, match="connectivity"):
        build_cost_graph(sc, connectivity=6)
    open_field = make_scenario("undulating", seed=0, n_rocks=0)
    t = open_field.terrain
    wall = [[0.0, y, 0.4] for y in np.arange(-21.0, 21.5, 0.5)]
    walled = dataclasses.replace(open_field, terrain=TerrainMap(t.heights, t.classes, t.resolution, obstacles=wall))
    with pytest.raises(NoPathError):
        oracle_plan(walled.terrain, walled.start, walled.goal, walled)


def test_with_margin_tightens_the_three_limits_and_refuses_a_margin_past_them():
    sc = make_scenario("hill", seed=0)
    tight = with_margin(sc, 5.0)
    for key in ("unsafe_slope_deg", "unsafe_pitch_deg", "unsafe_roll_deg"):
        assert getattr(tight.safety, key) == getattr(sc.safety, key) - 5.0
    assert tight.safety.fail_roll_deg == sc.safety.fail_roll_deg and tight.terrain is sc.terrain
    with pytest.raises(ValueError, match="margin_deg must be >= 0 .* got 20.0"):
        with_margin(sc, 20.0)  # the roll limit is 20 deg
    with pytest.raises(ValueError, match="got -1"):
        with_margin(sc, -1.0)


def test_margin_plan_is_the_oracle_at_no_margin_and_never_cheaper_with_one():
    for seed in (0, 3):
        sc = make_scenario("hill", seed=seed)
        free = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        same = margin_plan(sc, sc.start, sc.goal, 0.0)
        np.testing.assert_allclose(same.waypoints[1:-1], free.waypoints)  # plus the legs from start and to goal
        assert same.cost == pytest.approx(free.cost)
        tight = margin_plan(sc, sc.start, sc.goal, 5.0)
        graph = build_cost_graph(with_margin(sc, 5.0))
        inner = tight.waypoints[1:-1] if len(tight.waypoints) > 2 else tight.waypoints
        nodes = [graph.node_of(*p, sc.terrain) for p in inner]
        assert graph.safe[nodes].all()  # every graph node it visits keeps the margin
        assert tight.cost >= free.cost - 1e-6
        assert np.linalg.norm(np.diff(tight.waypoints, axis=0), axis=1).min() > 0  # no empty legs


def test_margin_plan_snaps_a_start_beyond_the_margin_to_the_nearest_kept_cell():
    sc = make_scenario("hill", seed=0)
    tight = with_margin(sc, 5.0)
    steep = (sc.terrain.slope > tight.safety.unsafe_slope) & (sc.terrain.slope <= sc.safety.unsafe_slope)
    i, j = np.argwhere(steep)[0]
    start = tuple(float(v) for v in sc.terrain.xy_of(i, j))
    plan = margin_plan(sc, start, sc.goal, 5.0)
    np.testing.assert_allclose(plan.waypoints[0], start)
    graph = build_cost_graph(tight)
    assert not np.diff(graph.matrix.indptr)[graph.node_of(*start, sc.terrain)]  # the margin drops its cell
    kept = np.flatnonzero(np.diff(graph.matrix.indptr) > 0)
    nearest = np.linalg.norm(graph.xy[kept] - np.asarray(start), axis=1).min()
    assert np.linalg.norm(plan.waypoints[1] - np.asarray(start)) == pytest.approx(nearest)
