"""quasinav-aggregate: turn the training runs below a folder (a sweep, or any folder of runs) into results
tables, mean ± 95% CI over seeds, and figures.

Runs are grouped by every config.yaml setting that differs between them (the seed and the resume-insensitive
keys aside) and named by the settings that tell them apart; each run counts once, with its latest evaluation
(its own, or a later quasinav-eval re-evaluation) unless --eval picks another.

    quasinav-aggregate --in outputs/sweeps/tightening/20261212-101500 --out results/tightening
    quasinav-aggregate --in outputs/runs --out results/runs --eval train    # the evaluations made by training
    quasinav-aggregate --in outputs/sweeps/binding --archive results/runs/binding --out results/binding
    quasinav-aggregate --in results/runs/table1 --out results/tables/table1 --runs-csv results/summary/runs.csv
    quasinav-aggregate --in results/runs/table2 results/runs/table1 --select algo.name=quasinav --out results/tables/table2

Several --in folders are tabulated together; --select KEY=VALUE (repeatable) keeps only the runs whose config has
that value, so one method's runs of another sweep can fill a table's cells (runs of different presets with the same
settings are one variant: the preset's name, `experiment`, does not make a variant).

Every output folder gets runs.csv: one row per run (scenario, algo, ablation, tightening, seed, episodes, backend,
frames, wall_s, git_sha, cpu, evaluation, run_dir, then every metric of its evaluation).

--archive first copies each run's record (config, metrics, evaluations; no checkpoints) below the given folder,
to be committed, and tabulates that copy: the tables then regenerate from the repository alone.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from quasinav.analysis.aggregate import (archive_runs, load_runs, parse_selection, plot_ablation_bars,
                                         plot_learning_curves, plot_success_vs_violation, write_runs_csv,
                                         write_tables)
from quasinav.cli.arguments import add_run_inputs, parser_for


def main(argv=None) -> None:
    parser = parser_for("quasinav-aggregate", __doc__)
    add_run_inputs(parser)
    parser.add_argument("--out", type=Path, required=True, help="the results folder to write")
    parser.add_argument("--eval", dest="evaluation", default="latest",
                        help="which evaluation of each run: latest, reverse (the latest eval.reverse=true one), "
                             "train (its own) or a re-evaluation's time stamp")
    parser.add_argument("--archive", type=Path, default=None,
                        help="copy the runs' records (no checkpoints) below this folder and tabulate the copy")
    parser.add_argument("--runs-csv", type=Path, default=None,
                        help="also write the one-row-per-run table here (always written as <out>/runs.csv)")
    parser.add_argument("--command", default=None, help="the sweep command to record in the tables "
                        "(default: this quasinav-aggregate command)")
    args = parser.parse_args(argv)
    command = args.command or shlex.join(["quasinav-aggregate", *(argv if argv is not None else sys.argv[1:])])
    try:
        select = parse_selection(args.select)
    except ValueError as err:
        parser.error(str(err))
    if args.archive is not None:
        if len(args.inputs) != 1 or select:
            parser.error("--archive copies one sweep: give a single --in and no --select (tabulate several "
                         "archives together in a second call)")
        print(f"archived {len(archive_runs(args.inputs[0], args.archive))} runs below {args.archive}")
        args.inputs = [args.archive]
    try:
        runs = load_runs(args.inputs, args.evaluation, select)
        paths = write_tables(runs, args.out, command)
    except (FileNotFoundError, ValueError) as err:
        parser.exit(1, f"quasinav-aggregate: {err}\n")
    paths += [plot_learning_curves(runs, args.out), plot_ablation_bars(runs, args.out),
              plot_success_vs_violation(runs, args.out),
              write_runs_csv(runs, args.out / "runs.csv")]
    if args.runs_csv is not None:
        paths.append(write_runs_csv(runs, args.runs_csv))
    print((args.out / "table_ablations.md").read_text())
    for p in paths:
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
