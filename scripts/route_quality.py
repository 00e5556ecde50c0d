"""Route quality of learned quasimetrics on held-out maps, offline (no RL): explore, train, plan, price.

    python scripts/route_quality.py [--eval-seeds 2000-2019] [--shift-maps 6] [--quick] [--out PATH]

Per scenario: twin transitions of an exploratory policy on the training maps (seeds 0..7), one quasimetric per
variant of :data:`quasinav.validation.route_quality.VARIANTS` trained on them (one torch thread), then on every
held-out map the Spearman of the learned edge weights with the exact edge energies, and per random start/goal
pair the exact energy of the learned, the shortest and the energy-weighted route over the grid-optimal energy,
all on the safe graph the agent plans on; the same on a distribution-shifted set. Writes the markdown report
(command, machine, load, seeds, wall time inside). Last line: ``learned_route_energy_ratio_max: <value>``, the
worst scenario's median ratio of the last (local-frame) variant, chosen before the held-out run.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from quasinav.analysis.reports import machine_description, script_command, write_report
from quasinav.terrain import SCENARIO_NAMES, make_scenario
from quasinav.validation.route_quality import (SHIFTS, VARIANTS, cost_per_metre_by_heading, explore, route_quality,
                                               shifted, train_variant)

TRAIN_MAPS = 8
# the budget (3000 updates, not 2000) was chosen on validation maps 500-509, never on the held-out ones
FULL = dict(num_envs=64, steps=1500, updates=3000, pairs=3, min_distance=15.0, params={})
QUICK = dict(num_envs=8, steps=40, updates=20, pairs=2, min_distance=3.0,
             params=dict(size=48, start_goal_offset=3.0, hill_height=1.0))


def seed_range(text: str) -> range:
    """``"A-B"`` -> ``range(A, B + 1)``; held-out seeds must not be training seeds."""
    try:
        first, last = (int(part) for part in text.split("-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seeds as A-B (e.g. 2000-2019), got {text!r}") from None
    if not TRAIN_MAPS <= first <= last:
        raise argparse.ArgumentTypeError(f"need {TRAIN_MAPS} <= A <= B (seeds 0..{TRAIN_MAPS - 1} are the training "
                                         f"maps), got {text!r}")
    return range(first, last + 1)


def _stats(values: np.ndarray) -> str:
    values = values[np.isfinite(values)]
    if not values.size:
        return "n/a | n/a | n/a"
    return f"{np.median(values):.3f} | {np.percentile(values, 90):.3f} | {values.max():.3f}"


def _table(title: str, results: dict, train_s: dict) -> list[str]:
    """One markdown table: a row per variant, then the shortest and the energy-weighted route."""
    rows = [f"**{title}**", "",
            "| d | inputs | frame | head | loss | train s | edge Spearman | learned route: median | p90 | max | "
            "direct d/D*: median |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, res in results.items():
        v = res["variant"]
        rows.append(f"| {name} | {v.inputs} | {v.frame} | {v.head} | {v.loss} | {train_s[name]:.0f} | "
                    f"{np.mean(res['spearman']):.3f} | {_stats(res['learned'])} | "
                    f"{np.nanmedian(res['direct']) if np.isfinite(res['direct']).any() else float('nan'):.3f} |")
    first = next(iter(results.values()))
    pairs = first["learned"].size
    rows.append(f"| shortest safe route (edge length) | | | | | | | {_stats(first['length'])} | |")
    rows.append(f"| energy-weighted route (the oracle) | | | | | | | {_stats(first['oracle'])} | |")
    return rows + ["", f"{pairs} start/goal pairs.", ""]


def _evaluate(trained: dict, scenarios, budget: dict) -> dict:
    out = {}
    for name, t in trained.items():
        per_map = [route_quality(t, sc, pairs=budget["pairs"], seed=sc.seed, min_distance=budget["min_distance"])
                   for sc in scenarios]
        out[name] = {key: np.concatenate([m[key] for m in per_map]) for key in per_map[0]} | {"variant": t.variant}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eval-seeds", type=seed_range, default=seed_range("2000-2019"),
                        help="held-out map seeds A-B (default 2000-2019)")
    parser.add_argument("--shift-maps", type=int, default=6, help="held-out maps of the distribution-shifted set")
    parser.add_argument("--quick", action="store_true", help="tiny maps and budgets (a smoke test, not a result)")
    parser.add_argument("--out", type=Path, default=Path("results/quasimetric_routes/route_quality.md"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    budget = QUICK if args.quick else FULL
    params, load = budget["params"], os.getloadavg()
    clock = time.perf_counter()
    lines = ["# Route quality of learned quasimetrics on held-out maps (offline, no RL)", "",
             f"Command: `{script_command(__file__)}`  ",
             f"Machine: {machine_description()}; load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
             f"(1 / 5 / 15 min) at the start: a shared VM, timings are lower bounds.  ",
             f"Training maps: seeds 0..{TRAIN_MAPS - 1} of each scenario; held-out maps: seeds "
             f"{args.eval_seeds.start}..{args.eval_seeds.stop - 1}; shifted set: the first {args.shift_maps} of "
             f"them, shifted.{' QUICK run: tiny maps and budgets, not a result.' if args.quick else ''}", "",
             "Data: per scenario, an exploratory twin rollout (`ExplorationPolicy`: straight runs at 0.8 m/s, the "
             "oracle's speed, from random starts and headings, broken by random turns in place) of "
             f"{budget['num_envs']} envs x {budget['steps']} steps; every variant learns its step energy (J) "
             f"in {budget['updates']} minibatches of 256. Cost loss: calibrated from that data "
             "(`cost_loss_calibration`: a median step costs 1, epsilon 5 % of it, offset the 95th percentile "
             "of random pairs' straight-line cost), multi-step constraint on segments of 1-16 steps; segment fit: "
             "the same segments, both ways.", "",
             "Variants (`VARIANTS`): inputs `position` = world (x, y, z) only, `terrain` = that plus the "
             "terrain read from the map (`QuasimetricState`); frame `world` compares the two states as they are, "
             "`local` with both positions taken relative to the first state (`local_frame`), so an edge's weight "
             "depends on the move and the terrain at its ends but not on where on the map it lies; loss `cost` = "
             "`QuasimetricCostLoss` (QRL: push random pairs apart under d(s, s') <= c), `contrastive` = the "
             "paper's loss, `segment` = `SegmentCostLoss`. Privileges: the terrain at the graph's nodes "
             "(and the grain everywhere) is read from the map.", "",
             "Routes: on the safe route graph the agent plans on (stride 2, 5 deg inside the slope limits), Dijkstra "
             "with the learned edge weights d(n, m), with edge lengths, and with the exact edge energies; each "
             "route's energy summed from the exact edge energies and divided by the grid-optimal energy "
             "(the energy-weighted Dijkstra distance on the same graph). Edge Spearman: learned weight vs exact "
             "energy over every edge, mean over maps. Direct d/D*: d(start, goal) in J over the grid-optimal "
             "energy (n/a: the contrastive d has no cost units).", ""]
    worst, calibration, headings = 0.0, [], []
    for name in SCENARIO_NAMES:
        train = [make_scenario(name, k, **params) for k in range(TRAIN_MAPS)]
        rollout = explore(train, num_envs=budget["num_envs"], steps=budget["steps"])
        trained, train_s = {}, {}
        for variant in VARIANTS:
            start = time.perf_counter()
            trained[variant.name] = train_variant(variant, rollout, train, updates=budget["updates"])
            train_s[variant.name] = time.perf_counter() - start
        qrl = trained["terrain QRL"]
        diag = qrl.diagnostics
        calibration.append(f"| {name} | {1 / qrl.cost_scale:.2f} | {diag['calibration/offset']:.0f} | "
                           f"{diag['calibration/epsilon']:.2f} | {diag['quasimetric/dist_random']:.0f} | "
                           f"{diag['quasimetric/violation']:.4f} | {diag['quasimetric/lagrange_multiplier']:.2f} |")
        held_out = [make_scenario(name, seed, **params) for seed in args.eval_seeds]
        moved = [shifted(name, seed, **params) for seed in list(args.eval_seeds)[:args.shift_maps]]
        results = _evaluate(trained, held_out, budget)
        lines += [f"## {name}", ""] + _table("held-out maps", results, train_s)
        lines += _table(f"shifted: {SHIFTS[name]}", _evaluate(trained, moved, budget), train_s)
        worst = max(worst, float(np.median(results[VARIANTS[-1].name]["learned"])))
        if name == "directional":
            for vname, t in trained.items():
                per_map = [cost_per_metre_by_heading(t, sc) for sc in held_out]
                keys = sorted(set.intersection(*(set(m) for m in per_map)))
                mean = {k: np.mean([m[k] for m in per_map], axis=0) for k in keys}
                headings.append((vname, mean))
    soils_dirs = list(headings[0][1])
    lines += ["## Direction-dependence on directional (held-out maps)", "",
              "Mean cost per metre (J/m) of the straight east- and westbound edges by soil (sand: the band, "
              "whose grain runs west, so eastbound is against it; grass: the rest, grain east); learned weights "
              "scaled to the true total. `true` is the exact edge energy.", "",
              "| d | " + " | ".join(f"{s} {d}" for s, d in soils_dirs) + " |",
              "|---|" + "---|" * len(soils_dirs),
              "| true | " + " | ".join(f"{headings[0][1][k][0]:.0f}" for k in soils_dirs) + " |"]
    lines += [f"| {vname} | " + " | ".join(f"{mean[k][1]:.0f}" if k in mean else "n/a" for k in soils_dirs) + " |"
              for vname, mean in headings]
    lines += ["", "## Calibration of the cost loss (terrain QRL), from the training data", "",
              "Derived before training (units: the median step's energy); after training: the mean d of a "
              "minibatch's random pairs, the local constraint's mean squared overshoot (to compare with "
              "epsilon^2) and its multiplier.", "",
              "| scenario | median step energy (J) = 1 unit | offset | epsilon | mean d of random pairs | "
              "constraint violation | lambda |", "|---|---|---|---|---|---|---|", *calibration, "",
              f"Wall time: {time.perf_counter() - clock:.0f} s; load average at the end "
              f"{os.getloadavg()[0]:.1f}.", "",
              f"Headline: the worst scenario's median learned-route ratio of `{VARIANTS[-1].name}`.", "",
              f"learned_route_energy_ratio_max: {worst:.3f}"]
    write_report(args.out, lines)


if __name__ == "__main__":
    main()
