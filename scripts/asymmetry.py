"""Asymmetric-cost handling, measured (Table I's "asymmetric cost handling" row): each method drives every held-out
pair both ways, A -> B (its evaluation) and B -> A (a re-evaluation with ``eval.reverse=true``), and its energy over
the grid-optimal energy *of that direction* is compared. A method that prices direction stays near the optimum both
ways; one that does not pays in the direction where the cheap route differs from the way back.

    for run in outputs/sweeps/table1/hill/*_seed[0-4]; do quasinav-eval run_dir=$run eval.reverse=true eval.workers=2; done
    python scripts/asymmetry.py --in outputs/sweeps/table1/hill --out results/tables/table1_asymmetry.md

Per scenario and method (runs grouped as in ``quasinav-aggregate``; only runs with a reverse evaluation): success
and energy / grid-optimal each way (mean over seeds of the seeds' episode means ± 95% t half-width), and B -> A minus
A -> B in energy / grid-optimal, paired per episode (both reached), with a t-interval over seeds and a two-level
bootstrap. Each pair is checked to join the same two points (the same straight-line distance). The oracle's own
asymmetry is given per scenario: the median over pairs of E*(B -> A) / E*(A -> B). Last line:
``reverse_minus_forward_ratio_<method>_<scenario>: <mean>`` for the first method listed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from quasinav.analysis.aggregate import group_runs, load_runs, parse_selection
from quasinav.analysis.confidence import format_interval, mean_ci
from quasinav.analysis.paired import paired_difference, same_straight_line, seed_means
from quasinav.analysis.reports import report_header, script_command, write_report
from quasinav.cli.arguments import add_run_inputs


def _level(values, digits: int) -> str:
    m, h, n = mean_ci(values)
    return "n/a" if n == 0 or np.isnan(m) else (f"{m:.{digits}f} ± {h:.{digits}f}" if n > 1 else f"{m:.{digits}f}")


def by_seed(runs) -> dict[int, list[dict]]:
    return {int(r["config"]["seed"]): r["per_episode"] for r in runs}


def oracle_asymmetry(forward: dict, reverse: dict) -> float:
    """Median over the pairs of E*(B -> A) / E*(A -> B), the grid-optimal energies each way."""
    ratios = [b["oracle_energy_J"] / a["oracle_energy_J"] for seed in forward.keys() & reverse.keys()
              for a, b in zip(forward[seed], reverse[seed])]
    return float(np.median(ratios)) if ratios else float("nan")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_inputs(parser)
    parser.add_argument("--out", type=Path, help="markdown report (default: print only)")
    args = parser.parse_args(argv)
    try:
        select = parse_selection(args.select)
        reverse = {r["run_dir"]: r for r in load_runs(args.inputs, "reverse", select)}
        runs = [r for r in load_runs(args.inputs, "latest", select) if r["run_dir"] in reverse]
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"asymmetry: {err}\n(reverse-evaluate runs first: quasinav-eval run_dir=<run> "
                         "eval.reverse=true)") from err
    command = script_command(__file__, argv)
    lines = ["# Asymmetric-cost handling: every held-out pair driven A -> B and B -> A", "",
             *report_header(command),
             f"Runs: {len(runs)} with a reverse evaluation, from {', '.join(f'`{p}`' for p in args.inputs)}.", "",
             "A -> B is each run's evaluation of the held-out pairs as drawn, B -> A its `eval.reverse=true` "
             "re-evaluation of the same pairs (same terrains, start and goal swapped, checked by straight-line "
             "distance). Energy / grid-optimal divides by the optimum of the direction driven. Cells: mean over "
             "seeds of each seed's episode mean ± 95% t half-width; the difference is paired per episode (both "
             "reached) with a t-interval over seeds and a 95% two-level bootstrap (seeds, then episodes). A driving "
             "overhead of the same joules both ways (turning, time) weighs more in the ratio of the cheaper "
             "direction: read the difference beside the oracle's asymmetry.", ""]
    headline = None
    groups = group_runs(runs)
    for scenario in sorted({s for s, _ in groups}):
        members = {label: rs for (s, label), rs in groups.items() if s == scenario}
        first = next(iter(members.values()))
        asym = oracle_asymmetry(by_seed(first), by_seed([reverse[r["run_dir"]] for r in first]))
        lines += [f"## {scenario} (the oracle's own asymmetry: median E*(B->A) / E*(A->B) = {asym:.3f})", "",
                  "| method | seeds | success A->B (%) | success B->A (%) | energy / grid-optimal A->B | "
                  "B->A | B->A - A->B (t) | bootstrap | pairs |", "|---|---|---|---|---|---|---|---|---|"]
        for label, rs in members.items():
            fwd, rev = by_seed(rs), by_seed([reverse[r["run_dir"]] for r in rs])
            d = paired_difference(rev, fwd, "oracle_energy_ratio", same_episode=same_straight_line)
            diff = "n/a" if np.isnan(d["mean"]) else f"{d['mean']:+.3f}" + (
                "" if np.isnan(d["half"]) else f" ± {d['half']:.3f}")
            boot = format_interval(d["boot_lo"], d["boot_hi"])
            lines.append(f"| {label} | {len(rs)} | {_level(seed_means(fwd, 'success', 100.0), 0)} | "
                         f"{_level(seed_means(rev, 'success', 100.0), 0)} | "
                         f"{_level(seed_means(fwd, 'oracle_energy_ratio'), 3)} | "
                         f"{_level(seed_means(rev, 'oracle_energy_ratio'), 3)} | {diff} | "
                         f"{boot} | {d['episodes']} |")
            if headline is None:
                headline = (f"reverse_minus_forward_ratio_{label.split(' ')[0]}_{scenario}", d["mean"])
        lines.append("")
    if args.out is not None:
        write_report(args.out, lines)
    else:
        print("\n".join(lines))
    print(f"{headline[0]}: {headline[1]:.4f}")


if __name__ == "__main__":
    main()
