"""Sim-to-sim gap: the oracle-following pure-pursuit controller on the same episodes in PyBullet and the twin.

For every scenario and seed (and the same map without rocks), both backends run the scenario's default
start -> goal episode with :class:`~quasinav.envs.controllers.OraclePursuitPolicy` (planned from the reset
observation); the table
compares success, energy (J, the shared analytic model on each backend's realised motion), safety
violations (steps flagged ``unsafe``) and episode length. Writes ``results/sim_to_sim.md``.

Usage:
    python scripts/sim_to_sim.py [--seeds 5] [--out results/sim_to_sim.md]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time

import torch

from quasinav.costs import Failure
from quasinav.envs import HuskyTerrainEnv
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.validation.sim_to_sim import scripted_episode_metrics
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.terrain import SCENARIO_NAMES, make_scenario
from quasinav.analysis.reports import script_command, write_report

BACKENDS = {"pybullet": HuskyTerrainEnv, "twin": TwinTerrainEnv}


def run_pair(scenario) -> dict[str, dict]:
    """Per-backend metrics (python scalars) of one scripted episode on ``scenario``."""
    out = {}
    for name, cls in BACKENDS.items():
        env = cls(scenario)
        try:
            td = env.reset()
            metrics = scripted_episode_metrics(env, OraclePursuitPolicy.plan(env, td), td)
            out[name] = {k: v.item() for k, v in metrics.items()}
        finally:
            env.close()
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default="results/sim_to_sim.md")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.time()
    rows = {}
    for name in SCENARIO_NAMES:
        for seed in range(args.seeds):
            has_rocks = len(make_scenario(name, seed).terrain.obstacles) > 0
            rows[name, "yes" if has_rocks else "none", seed] = run_pair(make_scenario(name, seed))
            if has_rocks:  # the same map with its rocks removed
                rows[name, "removed", seed] = run_pair(make_scenario(name, seed, n_rocks=0))

    def outcome(m):
        return "success" if m["success"] else Failure(m["failure_reason"]).name.lower()

    lines = [
        "# Sim-to-sim gap: oracle pure pursuit in PyBullet and in the twin",
        "",
        f"- command: `{script_command(__file__, argv)}`",
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
        f"- machine: {platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
        f"(shared), torch {torch.__version__}, 1 torch thread; runtime {time.time() - t0:.0f} s",
        "- controller: `OraclePursuitPolicy.plan(env, reset_td)` (energy oracle, 16-connected; lookahead 1 m, "
        "0.8 m/s); episodes: each scenario's default start and goal, `EnvSettings()` defaults",
        "- energy gap = twin / PyBullet - 1; violations = steps flagged `unsafe`; rocks: the scenario as generated"
        " (yes; none: it has no rocks) or the same map generated with `n_rocks=0` (removed; the twin models no rock"
        " contact)",
        "",
        "| scenario | rocks | seed | outcome PyBullet / twin | energy J PyBullet / twin | energy gap | violations "
        "PyBullet / twin | steps PyBullet / twin |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (name, rocks, seed), r in rows.items():
        p, t = r["pybullet"], r["twin"]
        lines.append(f"| {name} | {rocks} | {seed} | {outcome(p)} / {outcome(t)} | {p['energy']:.0f} / "
                     f"{t['energy']:.0f} | {t['energy'] / p['energy'] - 1:+.1%} | {p['unsafe_steps']} / "
                     f"{t['unsafe_steps']} | {p['steps']} / {t['steps']} |")
    lines += [
        "",
        "Per scenario (energy gap: mean and max |gap| over episodes both backends completed):",
        "",
        "| scenario | rocks | success PyBullet / twin | same outcome | mean energy gap | max abs energy gap | "
        "violation-step share PyBullet / twin |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, rocks in dict.fromkeys((n, k) for n, k, _ in rows):
        rs = [r for (n, k, _), r in rows.items() if (n, k) == (name, rocks)]
        both = [r["twin"]["energy"] / r["pybullet"]["energy"] - 1 for r in rs
                if r["twin"]["success"] and r["pybullet"]["success"]]
        same = sum(outcome(r["twin"]) == outcome(r["pybullet"]) for r in rs)
        share = {b: sum(r[b]["unsafe_steps"] for r in rs) / sum(r[b]["steps"] for r in rs) for b in BACKENDS}
        gaps = f"{sum(both) / len(both):+.1%} | {max(abs(g) for g in both):.1%}" if both else "- | -"
        lines.append(f"| {name} | {rocks} | {sum(r['pybullet']['success'] for r in rs)}/{len(rs)} / "
                     f"{sum(r['twin']['success'] for r in rs)}/{len(rs)} | {same}/{len(rs)} | {gaps} | "
                     f"{share['pybullet']:.1%} / {share['twin']:.1%} |")
    lines.append("")
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
