"""Held-out evaluation: fixed seeded terrains and start/goal pairs, deterministic policy, PyBullet by default.

Episode ``k`` of a scenario runs on map seed ``scenario.eval_map_offset + k`` (never a training map) from the
start/goal pair drawn by ``np.random.default_rng([eval.seed, k])``, so every method and seed is evaluated
on exactly the same episodes. Metrics: :mod:`quasinav.evaluation.episode_metrics`; the oracle is the grid-optimal route.

Episodes run in ``eval.workers`` forked processes (:mod:`quasinav.evaluation.worker_pool`) and give the same
results with any number of them: each seeds torch from (``eval.seed``, k) and uses one torch thread. Each
finished episode is written to ``<out_dir>/episodes/<k>.json`` (:mod:`quasinav.evaluation.episode_files`), so a
crash or a hang loses only its own episode and a rerun with the same ``policy_id`` runs only what is missing.
"""

from __future__ import annotations

import dataclasses
import logging
import time
import uuid
from pathlib import Path

import numpy as np
import torch
from scipy.sparse import csgraph
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from quasinav.agent.collect import derived_seed
from quasinav.agent.env_factory import env_settings, make_env
from quasinav.agent.threads import torch_threads
from quasinav.config.schema import option
from quasinav.evaluation.episode_files import episode_key, episode_settings, read_episode, write_episode
from quasinav.evaluation.episode_metrics import Episode, episode_metrics, route_cost_spearman, spearman, summarise
from quasinav.evaluation.figures import save_scenario_figure
from quasinav.evaluation.records import write_json
from quasinav.evaluation.worker_pool import available_cores, run_jobs
from quasinav.planning import build_cost_graph, oracle_plan
from quasinav.terrain import make_scenario
from quasinav.transforms.quasimetric_state import QM_SCALE, QuasimetricState

__all__ = ["held_out_episodes", "run_episode", "evaluate_policy", "quasimetric_spearman", "record_episode",
           "EvaluationError"]

log = logging.getLogger(__name__)

def held_out_episodes(cfg) -> list:
    """The evaluation scenarios, one per episode, each with its own held-out start and goal (swapped with
    ``eval.reverse``: the same pairs driven B -> A)."""
    name, params = option(cfg.scenario.name), dict(cfg.scenario.params)
    out = []
    for k in range(cfg.eval.episodes):
        sc = make_scenario(name, cfg.scenario.eval_map_offset + k, **params)
        start, goal = sc.sample_start_goal(np.random.default_rng([cfg.eval.seed, k]))
        if cfg.eval.reverse:
            start, goal = goal, start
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
                td = td["next"].copy()  # shallow: breaks the chain of steps without copying tensors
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


class EvaluationError(RuntimeError):
    """Some held-out episodes failed; the others are recorded in ``<out_dir>/episodes/``. ``failures`` maps each
    failed episode's index to why it failed."""

    def __init__(self, out_dir, failures: dict[int, str], scenarios):
        self.failures = failures
        lines = [f"episode {k} (map seed {scenarios[k].seed}): {reason}" for k, reason in sorted(failures.items())]
        super().__init__(f"{len(failures)} of {len(scenarios)} held-out episodes failed; the finished ones are in "
                         f"{Path(out_dir) / 'episodes'} and a rerun into {out_dir} with the same policy_id runs "
                         "only the missing ones:\n  " + "\n  ".join(lines))


def record_episode(cfg, policy_for, scenario, index: int, backend: str, out_dir, key: str) -> None:
    """Run held-out episode ``index`` (torch seeded from (``eval.seed``, ``index``), one thread; the caller's RNG
    state is left as it was) and write its metrics row and trajectory to ``episodes/<index>.json``."""
    with torch.random.fork_rng(devices=[]), torch_threads(1):  # as in a worker: in-process episodes compute alike
        torch.manual_seed(derived_seed(cfg.eval.seed, index))
        episode = run_episode(cfg, policy_for(scenario), scenario, backend)
    plan = oracle_plan(scenario.terrain, scenario.start, scenario.goal, scenario)
    row = episode_metrics(scenario, episode, plan, cfg.algo.cost_limit)
    write_episode(out_dir, index, key, dict(index=index, map_seed=int(scenario.seed), row=row,
                                            positions=episode.positions.tolist(),
                                            oracle_waypoints=np.asarray(plan.waypoints).tolist()))


def _worker_count(setting: int | None, episodes: int) -> int:
    workers = min(setting or available_cores(), max(episodes, 1))
    if workers > 1 and torch.cuda.is_initialized():
        log.warning("CUDA is initialised in this process, and forked workers cannot use it: evaluating in-process")
        return 1
    return workers


def evaluate_policy(cfg, policy_for, out_dir, *, frames: int = 0, backend: str | None = None,
                    quasimetric=None, guidance_for=None, policy_id: str | None = None) -> dict:
    """Evaluate on the held-out episodes; write ``eval.json`` and a trajectory figure into ``out_dir``.

    ``policy_for(scenario)`` returns the TensorDict policy for one episode (a learned policy ignores the
    scenario; a scripted oracle follower needs it); it is called in the episode's worker process. Episodes run
    in ``eval.workers`` forked processes (see :mod:`quasinav.evaluation.worker_pool`), each written to
    ``episodes/<k>.json`` as it finishes; results do not depend on the number of workers. If episodes fail
    (a crash, ``eval.episode_timeout_s``), the others still finish and :class:`EvaluationError` names the failed
    ones. ``policy_id`` identifies the policy (e.g. a checkpoint's frames and a hash of its state): a rerun into
    the same ``out_dir`` with the same ``policy_id`` and settings reuses the recorded episodes and runs only the
    missing ones; without it nothing recorded is reused. With ``quasimetric`` the Spearman correlation of its
    d(s, g) with the exact cost-to-go is reported too, and with ``guidance_for(scenario)`` (a planned
    :class:`~quasinav.planning.route_field.RouteGuidance`) that of its route cost-to-go.
    """
    start = time.perf_counter()
    backend = backend or option(cfg.eval.backend)
    out_dir = Path(out_dir)
    scenarios = held_out_episodes(cfg)
    settings = episode_settings(cfg, backend)
    policy_id = policy_id if policy_id is not None else f"unidentified-{uuid.uuid4().hex}"  # matches no file
    keys = [episode_key(policy_id, settings, dict(index=k, map_seed=int(sc.seed), start=[float(v) for v in sc.start],
                                                  goal=[float(v) for v in sc.goal]))
            for k, sc in enumerate(scenarios)]
    missing = [k for k, key in enumerate(keys) if read_episode(out_dir, k, key) is None]
    (out_dir / "eval.json").unlink(missing_ok=True)  # an earlier evaluation's record must not outlive a failure
    workers = _worker_count(cfg.eval.workers, len(missing))
    with tqdm(total=len(scenarios), initial=len(scenarios) - len(missing), desc=f"eval ({backend})", leave=False,
              disable=None) as bar:
        failures = run_jobs(
            lambda k: record_episode(cfg, policy_for, scenarios[k], k, backend, out_dir, keys[k]), missing,
            workers=workers, timeout_s=cfg.eval.episode_timeout_s, on_done=lambda k: bar.update(1))
    records = [read_episode(out_dir, k, key) for k, key in enumerate(keys)]
    failures.update({k: "finished without writing its episode file" for k, r in enumerate(records)
                     if r is None and k not in failures})
    if failures:
        raise EvaluationError(out_dir, failures, scenarios)
    rows = [r["row"] for r in records]
    metrics = summarise(rows)
    if quasimetric is not None:
        target = option(cfg.quasimetric.target)
        metrics["spearman_d_oracle"] = float(np.nanmean([
            quasimetric_spearman(quasimetric, sc, seed=k, objective=target) for k, sc in enumerate(scenarios[:3])]))
    if guidance_for is not None:
        metrics["spearman_route_oracle"] = float(np.nanmean([route_cost_spearman(guidance_for(sc), sc)
                                                             for sc in scenarios[:3]]))
    routes = {f"policy {rows[0]['energy_J']:.0f} J": np.array(records[0]["positions"]),
              f"grid-optimal {rows[0]['oracle_energy_J']:.0f} J": np.array(records[0]["oracle_waypoints"])}
    figure = save_scenario_figure(scenarios[0], out_dir / "eval_trajectory.png", routes)
    record = dict(scenario=option(cfg.scenario.name), algo=option(cfg.algo.name), ablation=cfg.ablation,
                  seed=int(cfg.seed), experiment=cfg.experiment, backend=backend, episodes=len(rows),
                  reverse=bool(cfg.eval.reverse),
                  frames=int(frames), metrics=metrics, per_episode=rows, figure=str(figure), workers=workers,
                  episodes_run=len(missing), wall_time_s=time.perf_counter() - start)
    write_json(out_dir / "eval.json", record)
    return record
