"""One validation row: train a (loss, head) preset on a world, compare it with D*, plan with it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from quasinav.evaluation.episode_metrics import spearman
from quasinav.planning.quasimetric_astar import QuasimetricAStar, astar
from quasinav.validation.gridworld.metrics import compare_with_ground_truth, potential_fit_r2
from quasinav.validation.gridworld.training import GridTrainConfig, train_quasimetric
from quasinav.validation.gridworld.world import GridWorld

# The presets the validation table and the slow tests use (``results/quasimetric_validation.md``).
PRESETS: dict[str, GridTrainConfig] = {
    "paper/asym_norm": GridTrainConfig(loss="paper", head="asym_norm", lr=1e-3, dynamics_coeff=1.0),
    "cost/asym_norm": GridTrainConfig(loss="cost", head="asym_norm"),
    "cost/iqe": GridTrainConfig(loss="cost", head="iqe", dim=256, components=32),
    "cost/asym_norm+iqe": GridTrainConfig(loss="cost", head="sum", dim=256, components=32),
}


def world_summary(world: GridWorld) -> dict[str, float]:
    """Ground-truth facts: Spearman(D*, steps), the size of D*'s asymmetry relative to its
    symmetric part (``mean |D* - D*^T| / mean (D* + D*^T)``) and the potential share of it."""
    d_star, steps = world.shortest_paths(), world.step_counts()
    off = ~np.eye(world.num_states, dtype=bool) & np.isfinite(d_star) & np.isfinite(d_star.T)
    return {
        "states": world.num_states,
        "spearman_dstar_steps": spearman(d_star[off], steps[off]),
        "dstar_asymmetry": float(np.abs(d_star - d_star.T)[off].mean() / (d_star + d_star.T)[off].mean()),
        "dstar_potential_r2": potential_fit_r2(d_star),
    }


def planner_metrics(world: GridWorld, loss, *, queries: int = 200, seed: int = 0) -> dict[str, float]:
    """A* with the calibrated learned heuristic vs Dijkstra on the true-cost graph, and
    Dijkstra on the learned-weight graph (true cost of its path over D*)."""
    d_star = world.shortest_paths()
    rng = np.random.default_rng(seed)
    starts, goals = np.nonzero(~np.eye(world.num_states, dtype=bool) & np.isfinite(d_star))
    pick = rng.choice(len(starts), size=min(queries, len(starts)), replace=False)
    nodes = torch.eye(world.num_states)
    encoder = loss.embedding.state_encoder
    heuristic = QuasimetricAStar(encoder, loss.head, nodes, world.costs)
    learned = QuasimetricAStar(encoder, loss.head, nodes, world.costs, mode="learned")
    optimal, astar_expanded, dijkstra_expanded, learned_ratio = 0, 0, 0, []
    for s, g in zip(starts[pick], goals[pick]):
        result, baseline = heuristic.plan(s, g), astar(world.costs, s, g)
        optimal += bool(np.isclose(result.cost, baseline.cost, rtol=1e-9))
        astar_expanded += result.expanded
        dijkstra_expanded += baseline.expanded
        path = learned.plan(s, g).path
        true_cost = sum(world.costs[a, b] for a, b in zip(path[:-1], path[1:]))
        learned_ratio.append(true_cost / d_star[s, g])
    return {
        "astar_optimal": optimal / len(pick),
        "astar_expansion_ratio": astar_expanded / dijkstra_expanded,
        "learned_graph_cost_ratio": float(np.mean(learned_ratio)),
        "kappa": heuristic.kappa,
    }


def validate(world: GridWorld, preset: str, **overrides) -> dict[str, float]:
    """Train ``PRESETS[preset]`` (with ``overrides``) on ``world``; all metrics in one dict."""
    torch.set_num_threads(1)
    loss, table = train_quasimetric(world, replace(PRESETS[preset], **overrides))
    return {**compare_with_ground_truth(world, table), **planner_metrics(world, loss)}
