"""``quasinav-aggregate``: turn a sweep's run directories into results tables (mean ± 95% CI over seeds) and
figures (:mod:`quasinav.analysis.aggregate`).

Example::

    quasinav-aggregate --in outputs/sweeps/table2/20261212-101500 --out results/table2
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quasinav.analysis.aggregate import load_runs, plot_ablation_bars, plot_learning_curves, write_tables


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Aggregate a sweep's eval.json files into results tables/figures.")
    parser.add_argument("--in", dest="inputs", type=Path, required=True, help="sweep (or runs) directory")
    parser.add_argument("--out", type=Path, required=True, help="results directory to write")
    parser.add_argument("--command", default=None, help="the sweep command to record in the tables")
    args = parser.parse_args(argv)
    runs = load_runs(args.inputs)
    command = args.command or f"quasinav-aggregate --in {args.inputs} --out {args.out}"
    paths = write_tables(runs, args.out, command)
    paths += [plot_learning_curves(runs, args.out), plot_ablation_bars(runs, args.out)]
    print((args.out / "table_ablations.md").read_text())
    for p in paths:
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
