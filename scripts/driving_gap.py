"""Where the energy goes: a run's held-out episodes against the grid-optimal route, term by term.

    python scripts/driving_gap.py --run results/demo/run --out results/driving_gap.md

Reads the run's ``config.yaml`` and its evaluation's ``episodes/<k>.json`` (driven positions and oracle waypoints),
prices both with the energy model's terms (:mod:`quasinav.analysis.driving_gap`) on each episode's map, and
reports, over the episodes that reached the goal, how much of the excess over the oracle each term carries. For a
run whose planner keeps a margin (``algo.route_margin_deg`` > 0) it also prices the cheapest route that keeps it, and
splits the excess into the margin's detour and the driving.
Last line: ``driven_over_oracle_energy: <sum of driven terms / sum of oracle terms>``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quasinav.analysis.driving_gap import TERMS, reached_totals, route_margin, run_gaps
from quasinav.analysis.reports import machine_description, script_command, write_report
from quasinav.costs import EnergyModel


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="a run folder (config.yaml and episodes/)")
    parser.add_argument("--out", type=Path, default=Path("results/driving_gap.md"))
    parser.add_argument("--route-speed", type=float, default=EnergyModel().config.nominal_speed,
                        help="m/s the oracle route is priced at (default: the planner's nominal speed)")
    args = parser.parse_args(argv)
    try:
        cfg, gaps = run_gaps(args.run, args.route_speed)
        total = reached_totals(gaps)
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(str(err)) from err
    reached = [g for _, g in gaps if g["reached"]]
    sums = {side: sum(total[side][k] for k in TERMS) for side in total}
    driven, oracle = sums["driven"], sums["oracle"]
    excess = driven - oracle
    margin = route_margin(cfg)
    command = script_command(__file__, argv)
    lines = ["# Where the energy goes: driven episodes vs the grid-optimal route", "", f"- command: `{command}`",
             f"- machine: {machine_description()}",
             f"- run: `{args.run}` ({cfg.scenario.name}, {cfg.algo.name}, ablation {cfg.ablation}, seed {cfg.seed}); "
             f"{len(gaps)} held-out episodes, {len(reached)} reached the goal (the sums below are over those)", "",
             "Both sides priced by the same energy model terms on the episode's map: the driven side step by step "
             f"from the 10 Hz positions, the oracle route segment by segment at {args.route_speed:g} m/s (the "
             f"planner's nominal speed is {EnergyModel().config.nominal_speed:g} m/s; the route has no acceleration or "
             "turning term).", ""]
    if "margin" in total:
        lines += [f"The run's planner keeps a {margin:g} deg margin inside the slope, pitch and roll limits. The "
                  "margin route is the cheapest route on the grid that keeps it (`quasinav.planning.margin_plan`), "
                  "priced like the oracle route: `margin - oracle` is what the margin's detour alone costs, "
                  "`driven - margin` what the driving adds on top.", "",
                  "| term | driven (J) | margin route (J) | oracle route (J) | driven - margin (J) | "
                  "margin - oracle (J) | share of the excess (driving / margin) |", "|---|---|---|---|---|---|---|"]
        for k in TERMS:
            d, m, o = (total[side][k] for side in ("driven", "margin", "oracle"))
            lines.append(f"| {k} | {d:.0f} | {m:.0f} | {o:.0f} | {d - m:+.0f} | {m - o:+.0f} | "
                         f"{100 * (d - m) / excess:.0f}% / {100 * (m - o) / excess:.0f}% |")
        m = sums["margin"]
        lines += [f"| **sum** | {driven:.0f} | {m:.0f} | {oracle:.0f} | {driven - m:+.0f} | {m - oracle:+.0f} | "
                  f"{100 * (driven - m) / excess:.0f}% / {100 * (m - oracle) / excess:.0f}% |", "",
                  f"- margin route / oracle (model terms): {m / oracle:.3f}; driven / margin route: {driven / m:.3f}"]
    else:
        lines += ["| term | driven (J) | oracle route (J) | excess (J) | share of the excess |", "|---|---|---|---|---|"]
        for k in TERMS:
            d, o = total["driven"][k], total["oracle"][k]
            lines.append(f"| {k} | {d:.0f} | {o:.0f} | {d - o:+.0f} | {100 * (d - o) / excess:.0f}% |")
        lines += [f"| **sum** | {driven:.0f} | {oracle:.0f} | {excess:+.0f} | 100% |", ""]
    lines += [f"- driven / oracle (model terms): {driven / oracle:.3f}; the episodes' own energy over the oracle's: "
              f"{sum(g['measured_J'] for g in reached) / sum(g['oracle_J'] for g in reached):.3f} "
              f"(driven terms / episode energy: {driven / sum(g['measured_J'] for g in reached):.3f})",
              f"- time: {total['driven']['time_s']:.0f} s driven vs {total['oracle']['time_s']:.0f} s at "
              f"{args.route_speed:g} m/s; path length {total['driven']['length_m']:.0f} m vs "
              f"{total['oracle']['length_m']:.0f} m"
              + (f" ({total['margin']['length_m']:.0f} m on the margin route)" if "margin" in total else "") + "; "
              f"mean speed {total['driven']['length_m'] / total['driven']['time_s']:.2f} m/s; stopped (< 0.05 m/s) "
              f"{sum(g['driven']['stopped_s'] for g in reached):.0f} s", "",
              "| episode | reached | driven J | oracle J | time s (driven / oracle) | length m (driven / oracle) |",
              "|---|---|---|---|---|---|"]
    for index, g in gaps:
        lines.append(f"| {index} | {'yes' if g['reached'] else 'no'} | {sum(g['driven'][k] for k in TERMS):.0f} | "
                     f"{sum(g['oracle'][k] for k in TERMS):.0f} | {g['driven']['time_s']:.0f} / "
                     f"{g['oracle']['time_s']:.0f} | {g['driven']['length_m']:.1f} / {g['oracle']['length_m']:.1f} |")
    write_report(args.out, lines)
    print(f"wrote {args.out}")
    print(f"driven_over_oracle_energy: {driven / oracle:.3f}")


if __name__ == "__main__":
    main()
