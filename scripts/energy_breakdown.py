"""Where each method's energy goes (Table I's energy-breakdown figure): for each method's run of ``--seed``, over
its held-out episodes that reached the goal, the driven energy split into the energy model's terms (base power x
time, acceleration, speed losses, terrain, turning; :mod:`quasinav.analysis.driving_gap`), in units of the
grid-optimal route's energy on those same episodes. The oracle route's own terms are the first bar of each panel.

    python scripts/energy_breakdown.py --in outputs/sweeps/table1/hill --seed 0 \
        --out results/figures/energy_breakdown_hill.png

Methods are the variants of ``quasinav-aggregate``; the episodes are the runs' recorded ones (``episodes/<k>.json``;
archives keep none). Writes the PNG and the same numbers as a markdown table beside it (``.md``). Last line:
``energy_breakdown_methods: <methods drawn>``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quasinav.analysis.aggregate import load_runs, parse_selection, runs_of_seed
from quasinav.analysis.driving_gap import TERMS, reached_totals, run_gaps
from quasinav.analysis.reports import report_header, script_command, write_report
from quasinav.cli.arguments import add_run_inputs
from quasinav.evaluation.figures import energy_breakdown_figure, save_figure

ORACLE = "grid-optimal route"


def breakdown(run_dir) -> tuple[dict[str, float], dict[str, float], int]:
    """The run's driven and its oracle routes' terms over its reached episodes, in units of the oracle's total,
    and how many episodes reached."""
    total = reached_totals(run_gaps(run_dir)[1])
    scale = sum(total["oracle"][k] for k in TERMS)
    return ({k: total["driven"][k] / scale for k in TERMS}, {k: total["oracle"][k] / scale for k in TERMS},
            total["driven"]["episodes"])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_inputs(parser)
    parser.add_argument("--seed", type=int, default=0, help="each method's run of this seed is priced")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write (and its .md table)")
    args = parser.parse_args(argv)
    command = script_command(__file__, argv)
    lines = ["# Where each method's energy goes, in units of the grid-optimal route's energy", "",
             *report_header(command),
             f"Each method's run of seed {args.seed}, over its held-out episodes that reached the goal, in units of "
             "the grid-optimal energy of those episodes; the first row splits the grid-optimal route's energy over "
             "the first method's reached episodes (a planned route has no acceleration or turning term).", ""]
    panels: dict[str, dict[str, dict[str, float]]] = {}
    try:
        seeded = runs_of_seed(load_runs(args.inputs, select=parse_selection(args.select)), args.seed)
        for scenario, runs in seeded.items():
            for label, run in runs.items():
                try:
                    driven, oracle, reached = breakdown(run["run_dir"])
                except ValueError:  # reached no goal: nothing to split
                    print(f"{scenario}, {label}: no held-out episode reached the goal (left out)")
                    continue
                bars = panels.setdefault(scenario, {})
                bars.setdefault(ORACLE, oracle)  # the first method's reached episodes price the reference bar
                bars[f"{label} ({reached} reached)"] = driven
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"energy_breakdown: {err}") from err
    if not panels:
        raise SystemExit(f"energy_breakdown: no run of seed {args.seed} reached a goal below "
                         f"{', '.join(map(str, args.inputs))}")
    for scenario, bars in sorted(panels.items()):
        lines += [f"## {scenario}", "", f"| method | {' | '.join(TERMS)} | total |", "|---|" + "---|" * (len(TERMS) + 1)]
        lines += [f"| {label} | {' | '.join(f'{b[k]:.3f}' for k in TERMS)} | {sum(b.values()):.3f} |"
                  for label, b in bars.items()]
        lines.append("")
    write_report(args.out.with_suffix(".md"), lines)
    print(f"wrote {save_figure(energy_breakdown_figure(dict(sorted(panels.items()))), args.out)}")
    print(f"energy_breakdown_methods: {sum(len(b) - 1 for b in panels.values())}")


if __name__ == "__main__":
    main()
