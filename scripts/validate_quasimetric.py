"""Validate the quasimetric losses, heads and planner against exact shortest-path costs D*.

Trains every preset of ``quasinav.validation.gridworld.PRESETS`` on the asymmetric-cost grid worlds
(slope, mud, vortex, one-way) and the three QuasiNav scenarios' cost models sampled on a
coarse grid, prints the tables and writes them, with the command and machine, to
``results/quasimetric_validation.md``.

    PYTHONPATH=. python scripts/validate_quasimetric.py
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import sys
import time

import torch

from quasinav.validation.gridworld import FIELDS, PRESETS, SCENARIOS, scenario_world, validate, world_summary
from quasinav.analysis.reports import write_report

ROW_KEYS = [
    ("spearman", "Spearman D*"),
    ("spearman_steps", "Spearman steps"),
    ("asym_corr", "asym corr"),
    ("d_over_dstar", "d/D* (median)"),
    ("potential_r2", "potential R2 of d"),
    ("greedy_success", "greedy success"),
    ("greedy_cost_ratio", "greedy cost ratio"),
    ("astar_optimal", "A* optimal"),
    ("astar_expansion_ratio", "A*/Dijkstra expansions"),
    ("learned_graph_cost_ratio", "learned-graph cost ratio"),
]
# A cost model is called potential-type when a potential explains this share of D*'s asymmetry.
POTENTIAL_R2_THRESHOLD = 0.95


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _fmt(x) -> str:
    return f"{x:.3f}" if isinstance(x, float) else str(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fields", nargs="*", default=list(FIELDS))
    parser.add_argument("--presets", nargs="*", default=list(PRESETS))
    parser.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    parser.add_argument("--scenario-presets", nargs="*", default=["cost/asym_norm", "cost/iqe"])
    parser.add_argument("--stride", type=int, default=8, help="coarsening of the scenario maps")
    parser.add_argument("--output", default="results/quasimetric_validation.md")
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.time()

    worlds = [(name, FIELDS[name](10), args.presets) for name in args.fields]
    worlds += [
        (name, scenario_world(name, stride=args.stride), args.scenario_presets)
        for name in args.scenarios
    ]
    summary_rows, rows, verdicts = [], [], []
    for name, world, presets in worlds:
        facts = world_summary(world)
        summary_rows.append([name] + [_fmt(v) for v in facts.values()])
        learned = {}
        for preset in presets:
            t0 = time.time()
            r = validate(world, preset)
            learned[preset] = r
            rows.append([name, preset] + [_fmt(r[k]) for k, _ in ROW_KEYS] + [f"{time.time() - t0:.0f}"])
            print(" | ".join(rows[-1]), flush=True)
        if name in args.scenarios:
            kind = (
                "potential-type: d_H suffices"
                if facts["dstar_potential_r2"] >= POTENTIAL_R2_THRESHOLD
                else "not potential-type: IQE needed"
            )
            asym = {p: _fmt(r["asym_corr"]) for p, r in learned.items()}
            verdicts.append([name, _fmt(facts["dstar_potential_r2"]), _fmt(facts["dstar_asymmetry"])]
                            + [asym.get(p, "-") for p in args.scenario_presets] + [kind])

    command = "PYTHONPATH=. python " + " ".join(shlex.quote(a) for a in sys.argv)
    machine = (
        f"{platform.node()}: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, torch {torch.__version__} ({torch.get_num_threads()} thread), "
        f"Python {platform.python_version()}"
    )
    report = "\n\n".join([
        "# Quasimetric validation against exact shortest-path costs D*",
        f"Command: `{command}`  \nMachine: {machine}  \n"
        f"Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, "
        f"total {time.time() - start:.0f} s. One seed (0) per row.",
        "## Worlds (ground truth)\n\n"
        "`dstar_asymmetry` = mean |D* - D*^T| / mean (D* + D*^T); `dstar_potential_r2` = share of "
        "D* - D*^T explained by a potential phi_i - phi_j (1 = zero circulation, what d_H can represent).\n\n"
        + _table(["world", "states", "Spearman(D*, steps)", "dstar_asymmetry", "dstar_potential_r2"], summary_rows),
        "## Learned quasimetrics\n\n"
        "Greedy: move to the neighbour minimising c(s, n) + d(n, g). A*: true edge costs, heuristic "
        "d(n, g) / max_edges(d / c), 200 queries. Learned graph: Dijkstra on edges weighted by d, "
        "true cost of its path / D*.\n\n"
        + _table(["world", "loss/head"] + [h for _, h in ROW_KEYS] + ["train s"], rows),
    ])
    if verdicts:
        report += "\n\n## Scenario cost models: potential-type or not\n\n" + (
            f"Rule: potential-type when dstar_potential_r2 >= {POTENTIAL_R2_THRESHOLD}.\n\n"
            + _table(["scenario", "dstar_potential_r2", "dstar_asymmetry"]
                     + [f"asym corr {p}" for p in args.scenario_presets] + ["verdict"], verdicts)
        )
    write_report(args.output, report)


if __name__ == "__main__":
    main()
