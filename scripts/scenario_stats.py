"""Per scenario: median straight/oracle energy ratio over seeds, and oracle planning time (default and 128x128 maps).

    python scripts/scenario_stats.py --seeds 20

Writes results/scenario_stats.md (command, machine and seeds at the top). Last line: ``name: value``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from quasinav.planning import build_cost_graph, oracle_plan, straight_line_cost
from quasinav.terrain import SCENARIO_NAMES, make_scenario
from quasinav.analysis.reports import write_report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("results/scenario_stats.md"))
    args = parser.parse_args()
    lines = [
        "# Scenario routing gap and oracle speed",
        "",
        f"Command: `python scripts/scenario_stats.py --seeds {args.seeds}`; machine: {platform.machine()}, {os.cpu_count()} cores,"
        f" {platform.system()}, Python {platform.python_version()}; seeds 0..{args.seeds - 1} (default start/goal).",
        "Ratio = analytic energy of the straight start-goal route / energy of the grid-optimal (16-connected) route.",
        "",
        "Times: median over seeds of building the directed 16-connected graph and of Dijkstra + path extraction,",
        "on the default map and on a 128 x 128 map (`size=128`).",
        "",
        "| scenario | median ratio | min | max | default map: build (s) | default: plan (s) | 128x128: build (s) | 128x128: plan (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    worst = np.inf
    for name in SCENARIO_NAMES:
        ratios, times = [], {"default": ([], []), "128": ([], [])}
        for seed in tqdm(range(args.seeds), desc=name, leave=False, disable=None):
            for size, (build_s, plan_s) in (("default", times["default"]), ("128", times["128"])):
                sc = make_scenario(name, seed) if size == "default" else make_scenario(name, seed, size=128)
                t0 = time.perf_counter()
                graph = build_cost_graph(sc)
                t1 = time.perf_counter()
                plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc, graph=graph)
                t2 = time.perf_counter()
                build_s.append(t1 - t0)
                plan_s.append(t2 - t1)
                if size == "default":
                    ratios.append(straight_line_cost(sc.terrain, sc.start, sc.goal, sc) / plan.energy)
        med = float(np.median(ratios))
        if name != "undulating":
            worst = min(worst, med)
        cells = " | ".join(f"{np.median(t):.3f}" for pair in times.values() for t in pair)
        lines.append(f"| {name} | {med:.3f} | {min(ratios):.3f} | {max(ratios):.3f} | {cells} |")
    write_report(args.out, lines)
    print(f"min_median_straight_over_oracle_hill_directional: {worst:.3f}")


if __name__ == "__main__":
    main()
