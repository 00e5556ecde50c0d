"""Episode metrics of the evaluation: success, energy (against the grid-optimal oracle), safety and
asymmetric-cost handling. Pure functions of a recorded trajectory and the scenario."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy import stats

from quasinav.planning import Plan, energy_profile
from quasinav.planning.route_field import RouteGuidance

__all__ = ["Episode", "episode_metrics", "summarise", "uphill_energy_share", "route_agreement", "spearman", "route_cost_spearman"]


@dataclass
class Episode:
    """One evaluated episode: ``positions`` (T+1, 2) metres from the start, per-step ``energy`` (T,) J and
    ``unsafe`` (T,) 0/1, whether the goal was reached, and the failure reason code (0 = none)."""

    positions: np.ndarray
    energy: np.ndarray
    unsafe: np.ndarray
    reached: bool
    failure: int

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2)
        self.energy = np.asarray(self.energy, dtype=np.float64).reshape(-1)
        self.unsafe = np.asarray(self.unsafe, dtype=np.float64).reshape(-1)
        if not (len(self.positions) == len(self.energy) + 1 == len(self.unsafe) + 1):
            raise ValueError(f"need T+1 positions for T energies/unsafe flags, got {len(self.positions)}, "
                             f"{len(self.energy)}, {len(self.unsafe)}")
        if (self.energy < 0).any() or not np.isfinite(self.energy).all():
            raise ValueError("per-step energy must be finite and >= 0")


def uphill_energy_share(scenario, positions: np.ndarray) -> float:
    """Share of a route's analytic energy spent on segments that climb (dz > 0)."""
    energies, dz = energy_profile(scenario, positions)
    total = energies.sum()
    return float(energies[dz > 0].sum() / total) if total > 0 else float("nan")


def route_agreement(positions: np.ndarray, route: np.ndarray, tolerance: float = 1.0) -> float:
    """Fraction of trajectory points within ``tolerance`` metres of the oracle polyline."""
    p = np.asarray(positions, dtype=np.float64)[:, None, :]
    a, b = np.asarray(route[:-1], np.float64)[None], np.asarray(route[1:], np.float64)[None]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / np.maximum((ab**2).sum(-1), 1e-12), 0, 1)
    dist = np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(-1)
    return float((dist <= tolerance).mean())


def spearman(predicted, truth) -> float:
    """Spearman rank correlation (NaN if either side is constant)."""
    return float(stats.spearmanr(predicted, truth).statistic)


def episode_metrics(scenario, episode: Episode, oracle: Plan, cost_limit: float) -> dict:
    """Per-episode metrics; ``success`` = goal reached with the episode's violation rate within ``cost_limit``."""
    start, goal = episode.positions[0], np.asarray(scenario.goal, dtype=np.float64)
    straight = float(np.linalg.norm(goal - start))
    travelled = float(np.linalg.norm(np.diff(episode.positions, axis=0), axis=-1).sum())
    energy = float(episode.energy.sum())
    progress = straight - float(np.linalg.norm(goal - episode.positions[-1]))
    steps = len(episode.unsafe)
    violation_rate = float(episode.unsafe.mean()) if steps else 0.0
    return dict(
        reached=float(episode.reached),
        success=float(episode.reached and violation_rate <= cost_limit),
        failure=int(episode.failure),
        energy_J=energy,
        energy_per_straight_m=energy / straight,
        energy_per_travelled_m=energy / travelled if travelled > 0 else float("nan"),
        progress_m=progress,
        oracle_energy_J=oracle.energy,
        oracle_energy_ratio=energy / oracle.energy if episode.reached else float("nan"),
        violation_rate=violation_rate,
        violation_episode=float(episode.unsafe.any()),
        steps=steps,
        uphill_energy_share=uphill_energy_share(scenario, episode.positions),
        oracle_uphill_energy_share=uphill_energy_share(scenario, oracle.waypoints),
        route_agreement=route_agreement(episode.positions, oracle.waypoints),
    )


def summarise(per_episode: list[dict]) -> dict:
    """Average per-episode metrics into one run-level record (the keys of eval.json's ``metrics``)."""
    def mean(key, rows=per_episode):
        vals = [r[key] for r in rows if r[key] == r[key]]  # drop NaN
        return float(np.mean(vals)) if vals else float("nan")

    return dict(
        success_rate=mean("success"),
        reach_rate=mean("reached"),
        energy_J=mean("energy_J"),
        energy_per_straight_m=mean("energy_per_straight_m"),
        energy_per_travelled_m=mean("energy_per_travelled_m"),
        # pooled over episodes: what a metre towards the goal cost (NaN if no episode made progress)
        energy_per_progress_m=(sum(r["energy_J"] for r in per_episode) / progress
                               if (progress := sum(max(r["progress_m"], 0.0) for r in per_episode)) > 0
                               else float("nan")),
        oracle_energy_ratio=mean("oracle_energy_ratio"),
        violation_rate=float(sum(r["violation_rate"] * r["steps"] for r in per_episode)
                             / max(1, sum(r["steps"] for r in per_episode))),
        violation_episodes=mean("violation_episode"),
        uphill_energy_share=mean("uphill_energy_share"),
        oracle_uphill_energy_share=mean("oracle_uphill_energy_share"),
        route_agreement=mean("route_agreement"),
    )


def route_cost_spearman(guidance: RouteGuidance, scenario) -> float:
    """Spearman of a planned one-env ``guidance``'s cost-to-go with the exact energy cost-to-go to the same
    goal over the graph nodes that reach it (how well the routes rank, whatever d's units)."""
    exact = RouteGuidance([scenario], "oracle", stride=guidance.stride, margin_deg=guidance.margin_deg)
    goal = torch.tensor([scenario.goal], dtype=torch.float32)
    exact.plan(torch.zeros(1, dtype=torch.long), goal)
    truth, reached = exact.cost_to_go[0].numpy(), exact.reached[0]
    return spearman(guidance.cost_to_go[0].numpy()[reached], truth[reached])
