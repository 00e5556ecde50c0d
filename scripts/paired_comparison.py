"""Paired held-out comparison of one variant against others, per scenario: each metric's ``a - b`` on the same
episodes, mean over seeds with a 95% t-interval over seeds and a two-level bootstrap (seeds, then episodes).

    python scripts/paired_comparison.py --in results/runs/quasimetric_routes --key ablation --a full \
        --b route_distance --out results/quasimetric_routes/in_loop.md
    python scripts/paired_comparison.py --in results/runs/table1 --key algo.name --a quasinav --b qrl ppo_lag
    python scripts/paired_comparison.py --in results/runs/table2 results/runs/table1 --select algo.name=quasinav \
        --key ablation --a full --b no_embedding safe_margin

Several ``--in`` folders are read together and ``--select KEY=VALUE`` keeps only the runs with that config value
(as in ``quasinav-aggregate``).

Runs are told apart by one config key (``--key``, as the flattened ``config.yaml`` names it); every other
setting of the compared runs should match (it is listed when it does not). Last line:
``<metric>_difference_<worst scenario>: <mean>`` for the energy ratio, where the worst scenario is the one
where ``a`` gains least against its first ``--b``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from quasinav.analysis.aggregate import SCENARIO_KEY, UNSET, load_runs, parse_selection, setting_of, variant_settings
from quasinav.analysis.confidence import format_interval, mean_ci
from quasinav.analysis.paired import PAIRED_METRICS, episodes_by_seed, paired_difference, seed_means
from quasinav.analysis.reports import report_header, script_command, write_report
from quasinav.cli.arguments import add_run_inputs

HEADLINE = "oracle_energy_ratio"


def _cell(mean: float, half: float, digits: int) -> str:
    if math.isnan(mean):
        return "n/a"
    return f"{mean:+.{digits}f} ± {half:.{digits}f}" if not math.isnan(half) else f"{mean:+.{digits}f}"


def _level(values, digits: int) -> str:
    m, h, n = mean_ci(values)
    return "n/a" if n == 0 else (f"{m:.{digits}f} ± {h:.{digits}f}" if n > 1 else f"{m:.{digits}f}")


def _differing_settings(runs, key: str) -> list[str]:
    """The variant settings (:func:`~quasinav.analysis.aggregate.variant_settings`) other than ``key`` and the
    scenario whose values differ between ``runs``."""
    settings = [variant_settings(r) for r in runs]
    keys = set().union(*settings) - {key, SCENARIO_KEY}
    return sorted(k for k in keys if len({s.get(k, UNSET) for s in settings}) > 1)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_inputs(parser)
    parser.add_argument("--key", required=True, help="the config key that names the variants, e.g. ablation")
    parser.add_argument("--a", required=True, help="the variant compared")
    parser.add_argument("--b", nargs="+", required=True, help="the variants it is compared against")
    parser.add_argument("--out", type=Path, help="markdown report (default: print only)")
    args = parser.parse_args(argv)
    try:
        runs = load_runs(args.inputs, select=parse_selection(args.select))
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(str(err)) from err
    inputs = ", ".join(f"`{p}`" for p in args.inputs) + "".join(f" with {s}" for s in args.select or [])
    values = {setting_of(r["config"], args.key) for r in runs}
    for name in (args.a, *args.b):
        if name not in values:
            raise SystemExit(f"no run with {args.key}={name} below {inputs} (found: {', '.join(sorted(values))})")
    command = script_command(__file__, argv)
    scenarios = sorted({r["config"][SCENARIO_KEY] for r in runs})
    compared = [r for r in runs if setting_of(r["config"], args.key) in (args.a, *args.b)]
    lines = [f"# Paired held-out comparison: {args.key}={args.a} against {', '.join(args.b)}", "",
             *report_header(command),
             f"Runs: {len(compared)} from {inputs}; each scenario's runs of one seed evaluate on the same "
             "held-out PyBullet episodes (checked: the same grid-optimal energies).  ",
             f"Other settings that differ between the compared runs: "
             f"{', '.join(_differing_settings(compared, args.key)) or 'none'}.", "",
             "Cells: `a`, `b`: mean over seeds of each seed's episode mean ± 95% t half-width; `a - b`: the mean "
             "over seeds of each seed's mean paired episode difference ± 95% t half-width over seeds, and the 95% "
             "two-level bootstrap interval (seeds, then episodes; 4000 draws). The energy ratio pairs only episodes "
             "that both reached.", ""]
    headline = {}
    for scenario in scenarios:
        pick = lambda name: episodes_by_seed(  # noqa: E731
            runs, lambda r: r["config"][SCENARIO_KEY] == scenario and setting_of(r["config"], args.key) == name)
        a = pick(args.a)
        for b_name in args.b:
            b = pick(b_name)
            if not (set(a) & set(b)):
                continue
            lines += [f"## {scenario}: {args.a} - {b_name}", "",
                      f"| metric | {args.a} | {b_name} | {args.a} - {b_name} (t) | bootstrap | seeds | pairs |",
                      "|---|---|---|---|---|---|---|"]
            for metric, label, scale in PAIRED_METRICS:
                digits = 3 if scale == 1.0 and "ratio" in metric else 1
                d = paired_difference(a, b, metric, scale)
                lines.append(f"| {label} | {_level(seed_means(a, metric, scale), digits)} | "
                             f"{_level(seed_means(b, metric, scale), digits)} | {_cell(d['mean'], d['half'], digits)}"
                             f" | {format_interval(d['boot_lo'], d['boot_hi'], digits)} | {d['seeds']} | "
                             f"{d['episodes']} |")
                if metric == HEADLINE and b_name == args.b[0]:
                    headline[scenario] = d["mean"]
            lines.append("")
    if not headline:
        raise SystemExit(f"no scenario has runs of both {args.a} and {args.b[0]} with common seeds")
    if args.out is not None:
        write_report(args.out, lines)
    else:
        print("\n".join(lines))
    worst = max(headline, key=lambda s: (math.isnan(headline[s]), headline[s]))
    print(f"{HEADLINE}_difference_{worst}: {headline[worst]:.4f}")


if __name__ == "__main__":
    main()
