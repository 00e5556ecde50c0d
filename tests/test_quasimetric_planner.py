"""Tests of the Proposition 1 planner (quasinav.planning.quasimetric_astar)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import torch
from scipy.sparse.csgraph import dijkstra
from tensordict import TensorDict
from torch import nn

from quasinav.validation.gridworld import FIELDS
from quasinav.planning.quasimetric_astar import (
    QuasimetricAStar,
    QuasimetricPlanner,
    astar,
    calibration_factor,
)
from quasinav.quasimetrics import AsymmetricNormHead, IQEHead


def _queries(n: int, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.integers(n, size=(count, 2))
    return q[q[:, 0] != q[:, 1]]


def _path_cost(costs: sp.csr_matrix, path: list[int]) -> float:
    return float(sum(costs[a, b] for a, b in zip(path[:-1], path[1:])))


def _random_graph(n: int, seed: int) -> sp.csr_matrix:
    rng = np.random.default_rng(seed)
    dense = np.where(rng.random((n, n)) < 0.15, rng.uniform(0.1, 5.0, (n, n)), 0.0)
    np.fill_diagonal(dense, 0.0)
    return sp.csr_matrix(dense)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dijkstra_mode_matches_scipy(seed):
    graph = _random_graph(40, seed)
    reference = dijkstra(graph, directed=True)
    for s, g in _queries(40, 60, seed):
        result = astar(graph, s, g)
        if np.isinf(reference[s, g]):
            assert result.path == [] and np.isinf(result.cost)
        else:
            assert result.cost == pytest.approx(reference[s, g], rel=1e-12)
            assert result.path[0] == s and result.path[-1] == g
            assert _path_cost(graph, result.path) == pytest.approx(result.cost, rel=1e-12)


def test_exact_heuristic_expands_only_the_path():
    world = FIELDS["vortex"](8)
    d_star = world.shortest_paths()
    for s, g in _queries(world.num_states, 30, 0):
        result = astar(world.costs, s, g, heuristic=d_star[:, g])
        assert result.cost == pytest.approx(d_star[s, g])
        assert result.expanded == len(result.path)


def test_calibration_factor():
    assert calibration_factor(np.array([2.0, 1.0]), np.array([1.0, 4.0])) == pytest.approx(2.0, rel=1e-4)
    assert calibration_factor(np.array([0.0, 0.0]), np.array([1.0, 0.0])) == pytest.approx(1.0, rel=1e-4)
    with pytest.raises(ValueError, match="zero cost"):
        calibration_factor(np.array([1.0]), np.array([0.0]))
    with pytest.raises(ValueError, match="non-negative"):
        calibration_factor(np.array([1.0]), np.array([-1.0]))


def _planners(world, seed: int):
    """A Manhattan-type d_H on positions and a random IQE on random embeddings."""
    torch.manual_seed(seed)
    xy = torch.as_tensor(world.xy, dtype=torch.float32)
    yield QuasimetricAStar(nn.Identity(), AsymmetricNormHead(2), xy, world.costs)
    one_hot = torch.eye(world.num_states)
    yield QuasimetricAStar(nn.Linear(world.num_states, 16), IQEHead(16, components=4), one_hot, world.costs)


@pytest.mark.parametrize("field", ["slope", "vortex", "one_way"])
def test_calibrated_astar_is_optimal_consistent_and_cheaper(field):
    world = FIELDS[field](10)
    d_star = world.shortest_paths()
    src, dst, cost = world.edges
    informative_gain = []
    for planner in _planners(world, 0):
        dijkstra_expanded, astar_expanded = 0, 0
        for s, g in _queries(world.num_states, 40, 1):
            h = planner.heuristic(g)
            assert (h[src] - cost - h[dst]).max() <= 1e-9  # consistency on every edge
            assert (h <= d_star[:, g] + 1e-9).all()  # admissible
            result = planner.plan(s, g)
            assert result.cost == pytest.approx(d_star[s, g], rel=1e-9)
            baseline = astar(world.costs, s, g)
            assert result.expanded <= baseline.expanded
            astar_expanded += result.expanded
            dijkstra_expanded += baseline.expanded
        informative_gain.append(astar_expanded / dijkstra_expanded)
    assert informative_gain[0] < 0.8  # the Manhattan-type heuristic prunes the search


def test_learned_mode_searches_learned_weights():
    world = FIELDS["slope"](6)
    xy = torch.as_tensor(world.xy, dtype=torch.float32)
    planner = QuasimetricAStar(nn.Identity(), AsymmetricNormHead(2), xy, world.costs, mode="learned")
    for s, g in _queries(world.num_states, 20, 2):
        result = planner.plan(s, g)
        assert result.path[0] == s and result.path[-1] == g
        # every step is a real edge and the learned 0.5 * L1 weight of a move is 0.5
        assert all(world.costs[a, b] > 0 for a, b in zip(result.path[:-1], result.path[1:]))
        assert result.cost == pytest.approx(0.5 * (len(result.path) - 1), rel=1e-5)


def test_planner_module_writes_subgoal():
    world = FIELDS["slope"](6)
    xy = torch.as_tensor(world.xy, dtype=torch.float32)
    planner = QuasimetricPlanner(nn.Identity(), AsymmetricNormHead(2), xy, world.costs, lookahead=2)
    d_star = world.shortest_paths()
    queries = _queries(world.num_states, 10, 3)
    td = TensorDict({"observation": xy[queries[:, 0]] + 0.1, "goal": xy[queries[:, 1]]}, batch_size=[len(queries)])
    out = planner(td)
    assert out["subgoal"].shape == (len(queries), 2)
    for (s, g), sub in zip(queries, out["subgoal"]):
        k = int(torch.cdist(sub[None], xy).argmin())
        # the subgoal lies on an optimal path: D*(s, k) + D*(k, g) = D*(s, g)
        assert d_star[s, k] + d_star[k, g] == pytest.approx(d_star[s, g])
    at_goal = TensorDict({"observation": xy[:1], "goal": xy[:1]}, batch_size=[1])
    torch.testing.assert_close(planner(at_goal)["subgoal"], xy[:1])


def test_planner_validation():
    world = FIELDS["slope"](4)
    xy = torch.as_tensor(world.xy, dtype=torch.float32)
    with pytest.raises(ValueError, match="mode"):
        QuasimetricAStar(nn.Identity(), AsymmetricNormHead(2), xy, world.costs, mode="greedy")
    with pytest.raises(ValueError, match="node_observations"):
        QuasimetricAStar(nn.Identity(), AsymmetricNormHead(2), xy[:3], world.costs)
    bad = world.costs.copy()
    bad.data[0] = -1.0
    with pytest.raises(ValueError, match="non-negative"):
        astar(bad, 0, 1)


if __name__ == "__main__":
    pytest.main([__file__])
