"""Held-out evaluation: fixed seeded terrains and start/goal pairs, deterministic policy, PyBullet by default.

Episode ``k`` of a scenario runs on map seed ``scenario.eval_map_offset + k`` (never a training map) from the
start/goal pair drawn by ``np.random.default_rng([eval.seed, k])``, so every method and seed is evaluated
on exactly the same episodes. Metrics: :mod:`quasinav.evaluation.episode_metrics`; the oracle is the grid-optimal route.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
from scipy.sparse import csgraph
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from quasinav.agent.env_factory import env_settings, make_env
from quasinav.transforms.quasimetric_state import QM_SCALE, QuasimetricState
from quasinav.planning.route_field import route_cost_spearman
from quasinav.config.schema import option
from quasinav.evaluation.episode_metrics import Episode, episode_metrics, spearman, summarise
from quasinav.planning import build_cost_graph, oracle_plan
from quasinav.evaluation.figures import save_scenario_figure
from quasinav.evaluation.records import write_json
from quasinav.terrain import make_scenario

__all__ = ["held_out_episodes", "run_episode", "evaluate_policy", "quasimetric_spearman"]


def held_out_episodes(cfg) -> list:
    """The evaluation scenarios, one per episode, each with its own held-out start and goal."""
    name, params = option(cfg.scenario.name), dict(cfg.scenario.params)
    out = []
    for k in range(cfg.eval.episodes):
        sc = make_scenario(name, cfg.scenario.eval_map_offset + k, **params)
        start, goal = sc.sample_start_goal(np.random.default_rng([cfg.eval.seed, k]))
        out.append(dataclasses.replace(sc, start=start, goal=goal))
    return out


@torch.no_grad()
def run_episode(cfg, policy, scenario, backend: str) -> Episode:
    """Drive ``policy`` deterministically on one scenario from its start to done; return the trajectory."""
    env = make_env(backend, scenario, 1, cfg.eval.seed, max_steps=cfg.eval.max_steps, device=cfg.env.device,
                   qm_inputs=option(cfg.quasimetric.inputs), **env_settings(cfg.env, backend))
    try:
        td = env.reset()
        positions, energy, unsafe = [td["pose"][0, :2].tolist()], [], []
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            for _ in range(cfg.eval.max_steps):
                td = env.step(policy(td))
                nxt = td["next"]
                positions.append(nxt["pose"][0, :2].tolist())
                energy.append(float(nxt["energy"]))
                unsafe.append(float(nxt["unsafe"]))
                if bool(nxt["done"]):
                    break
                td = td["next"].clone()
        return Episode(np.array(positions), np.array(energy), np.array(unsafe), bool(nxt["success"]),
                       int(nxt["failure_reason"]))
    finally:
        env.close()


@torch.no_grad()
def quasimetric_spearman(model, scenario, pairs: int = 64, seed: int = 0, scale: float = QM_SCALE,
                         objective: str = "energy") -> float:
    """Spearman between the learned d(s, g) and the exact cost-to-go (``objective``: the target d learns,
    ``"energy"`` or the scenario ``"cost"``) on random free cell pairs."""
    rng = np.random.default_rng(seed)
    graph = build_cost_graph(scenario, objective={"cost": "scenario"}.get(objective, objective), stride=2)
    free = np.flatnonzero(graph.safe)
    src, dst = rng.choice(free, pairs), rng.choice(free, pairs)
    dist = csgraph.dijkstra(graph.matrix, indices=np.unique(src))
    row = {s: i for i, s in enumerate(np.unique(src))}
    truth = np.array([dist[row[s], d] for s, d in zip(src, dst)])
    ok = np.isfinite(truth)
    t = scenario.terrain
    qm_state = QuasimetricState([scenario], model.inputs, scale)

    def state(nodes):
        xy = graph.xy[nodes]
        return qm_state(torch.tensor(np.column_stack([xy, t.height_at(xy[:, 0], xy[:, 1])])),
                        torch.zeros(len(nodes), dtype=torch.long))

    d = model.distance(state(src[ok]), state(dst[ok])).numpy()
    return spearman(d, truth[ok])


def evaluate_policy(cfg, policy_for, out_dir, *, frames: int = 0, backend: str | None = None,
                    quasimetric=None, guidance_for=None) -> dict:
    """Evaluate on the held-out episodes; write ``eval.json`` and a trajectory figure into ``out_dir``.

    ``policy_for(scenario)`` returns the TensorDict policy for one episode (a learned policy ignores the
    scenario; a scripted oracle follower needs it). With ``quasimetric`` the Spearman correlation of its
    d(s, g) with the exact cost-to-go is reported too, and with ``guidance_for(scenario)`` (a planned
    :class:`~quasinav.planning.route_field.RouteGuidance`) that of its route cost-to-go.
    """
    backend = backend or option(cfg.eval.backend)
    out_dir = Path(out_dir)
    scenarios = held_out_episodes(cfg)
    rows, routes = [], {}
    for k, sc in enumerate(tqdm(scenarios, desc=f"eval ({backend})", leave=False, disable=None)):
        ep = run_episode(cfg, policy_for(sc), sc, backend)
        plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        rows.append(episode_metrics(sc, ep, plan, cfg.algo.cost_limit))
        if k == 0:
            routes = {f"policy {rows[0]['energy_J']:.0f} J": ep.positions, f"grid-optimal {plan.energy:.0f} J":
                      plan.waypoints}
    metrics = summarise(rows)
    if quasimetric is not None:
        target = option(cfg.quasimetric.target)
        metrics["spearman_d_oracle"] = float(np.nanmean([
            quasimetric_spearman(quasimetric, sc, seed=k, objective=target) for k, sc in enumerate(scenarios[:3])]))
    if guidance_for is not None:
        metrics["spearman_route_oracle"] = float(np.nanmean([route_cost_spearman(guidance_for(sc), sc)
                                                             for sc in scenarios[:3]]))
    figure = save_scenario_figure(scenarios[0], out_dir / "eval_trajectory.png", routes)
    record = dict(scenario=option(cfg.scenario.name), algo=option(cfg.algo.name), ablation=cfg.ablation,
                  seed=int(cfg.seed), experiment=cfg.experiment, backend=backend, episodes=len(rows),
                  frames=int(frames), metrics=metrics, per_episode=rows, figure=str(figure))
    write_json(out_dir / "eval.json", record)
    return record
