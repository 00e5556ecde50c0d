"""Turn a sweep's run directories into results tables (mean ± 95% CI over seeds) and figures.

Each run directory holds ``eval.json`` (written by :mod:`quasinav.evaluate`), ``metrics.csv`` and
``.hydra/``; ``quasinav-aggregate --in outputs/sweeps/<name>/<time> --out results/<name>`` finds every
``eval.json`` below ``--in``. The seed is the unit of replication: episodes are averaged within a run
first, then runs are summarised per (scenario, algo, ablation).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quasinav.run_logger import read_metrics  # noqa: E402
from quasinav.stats import format_mean_ci, mean_ci  # noqa: E402

__all__ = ["load_runs", "write_tables", "plot_learning_curves", "plot_ablation_bars", "main"]

# (metric key in eval.json, column title, scale for display)
TABLE_METRICS = [
    ("success_rate", "Success (%)", 100.0),
    ("energy_per_straight_m", "Energy (J per straight-line m)", 1.0),
    ("energy_per_travelled_m", "Energy (J per travelled m)", 1.0),
    ("energy_per_progress_m", "Energy (J per m of progress to the goal)", 1.0),
    ("oracle_energy_ratio", "Energy / grid-optimal", 1.0),
    ("violation_rate", "Safety violations (% of steps)", 100.0),
    ("violation_episodes", "Episodes with a violation (%)", 100.0),
    ("uphill_energy_share", "Uphill share of energy", 1.0),
    ("spearman_d_oracle", "Spearman(d, oracle cost)", 1.0),
    ("spearman_route_oracle", "Spearman(route cost, oracle cost)", 1.0),
]


def load_runs(root) -> list[dict]:
    """The ``eval.json`` of every training run below ``root`` (a directory with ``metrics.csv``), each with
    its run directory under ``"run_dir"``. Re-evaluations by ``quasinav-eval`` (``<run>/eval/<time>/``) are
    not training runs and are left out, so no seed counts twice."""
    runs = []
    for path in sorted(Path(root).rglob("eval.json")):
        if not (path.parent / "metrics.csv").exists():
            continue
        record = json.loads(path.read_text())
        record["run_dir"] = str(path.parent)
        runs.append(record)
    if not runs:
        raise FileNotFoundError(f"no eval.json of a training run (next to metrics.csv) found below {root}")
    return runs


def _groups(runs) -> dict[tuple[str, str, str], list[dict]]:
    groups = defaultdict(list)
    for r in runs:
        groups[(r["scenario"], r["algo"], r["ablation"])].append(r)
    return dict(sorted(groups.items()))


def _variant(algo: str, ablation: str) -> str:
    return algo if ablation == "full" else f"{algo} ({ablation})"


def write_tables(runs, out: Path, command: str) -> list[Path]:
    """Write the Table I layout (metrics x methods, scenarios as columns) and the Table II layout
    (configurations x success/energy/safety) as markdown and csv; returns the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    groups = _groups(runs)
    scenarios = sorted({k[0] for k in groups})
    variants = sorted({(k[1], k[2]) for k in groups}, key=lambda v: (v[0] != "quasinav", v))
    seeds = sorted({r["seed"] for r in runs})
    frames = sorted({r.get("frames", 0) for r in runs})
    header = [
        f"Command: `{command}`",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.system()}; evaluated in "
        f"{', '.join(sorted({r['backend'] for r in runs}))}; seeds {seeds}; "
        f"{sorted({r['episodes'] for r in runs})} held-out episodes per run; training frames {frames}.",
        "Cells: mean ± 95% Student-t half-width over seeds (n = number of seeds).",
        "",
    ]
    md = ["# Method comparison (paper Table I layout)", "", *header,
          "| metric | method | " + " | ".join(scenarios) + " |", "|---|---|" + "---|" * len(scenarios)]
    rows_csv = [["metric", "method", "scenario", "mean", "ci95_half_width", "n_seeds"]]
    for key, title, scale in TABLE_METRICS:
        for algo, ablation in variants:
            cells = []
            for sc in scenarios:
                vals = [r["metrics"].get(key, np.nan) * scale for r in groups.get((sc, algo, ablation), [])]
                vals = [v for v in vals if v is not None]
                cells.append(format_mean_ci(vals, digits=2 if scale == 1.0 and key != "energy_per_straight_m" else 1))
                m, h, n = mean_ci(vals)
                rows_csv.append([key, _variant(algo, ablation), sc, m, h, n])
            md.append(f"| {title} | {_variant(algo, ablation)} | " + " | ".join(cells) + " |")
    paths = [out / "table_methods.md", out / "table_methods.csv"]
    paths[0].write_text("\n".join(md) + "\n")
    with open(paths[1], "w", newline="") as f:
        csv.writer(f).writerows(rows_csv)

    # energy per metre of progress: per straight-line metre would rank a policy that fails early as frugal
    ablation_cols = [("success_rate", "Success Rate (%)", 100.0, 1),
                     ("energy_per_progress_m", "Energy (J per m of progress)", 1.0, 1),
                     ("oracle_energy_ratio", "Energy / grid-optimal (reached)", 1.0, 2),
                     ("violation_rate", "Safety Violations (%)", 100.0, 1)]
    md2 = ["# Ablations (paper Table II layout)", "", *header]
    for sc in scenarios:
        md2 += [f"## {sc}", "", "| configuration | " + " | ".join(c[1] for c in ablation_cols) + " |",
                "|---|" + "---|" * len(ablation_cols)]
        for (s, algo, ablation), rs in groups.items():
            if s == sc:
                md2.append(f"| {_variant(algo, ablation)} | " + " | ".join(
                    format_mean_ci([r["metrics"].get(k, np.nan) * scale for r in rs], digits)
                    for k, _, scale, digits in ablation_cols)
                    + " |")
        md2.append("")
    paths.append(out / "table_ablations.md")
    paths[-1].write_text("\n".join(md2))
    return paths


def plot_learning_curves(runs, out: Path, key: str = "train/success_rate") -> Path:
    """Mean ± one std across seeds of ``key`` against training frames, one panel per scenario."""
    groups = _groups(runs)
    scenarios = sorted({k[0] for k in groups})
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 3.4), squeeze=False)
    for ax, sc in zip(axes[0], scenarios):
        for (s, algo, ablation), rs in groups.items():
            if s != sc:
                continue
            curves = [read_metrics(Path(r["run_dir"]) / "metrics.csv").get(key, []) for r in rs]
            curves = [c for c in curves if c]
            if not curves:
                continue
            length = min(len(c) for c in curves)
            steps = np.array([c[i][0] for i in range(length) for c in curves[:1]])
            values = np.array([[c[i][1] for i in range(length)] for c in curves])
            mean, std = values.mean(0), values.std(0)
            ax.plot(steps, mean, label=_variant(algo, ablation))
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
        ax.set_title(sc)
        ax.set_xlabel("env frames")
        ax.set_ylabel(key)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / f"curves_{key.replace('/', '_')}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ablation_bars(runs, out: Path) -> Path:
    """Bars with 95% CIs of success, energy per metre of progress and violations per configuration."""
    groups = _groups(runs)
    cols = [("success_rate", "success (%)", 100.0), ("energy_per_progress_m", "J per m of progress", 1.0),
            ("violation_rate", "violations (% steps)", 100.0)]
    fig, axes = plt.subplots(1, len(cols), figsize=(4.2 * len(cols), 3.4))
    labels = [f"{s}\n{_variant(a, b)}" for s, a, b in groups]
    for ax, (key, title, scale) in zip(axes, cols):
        stats = [mean_ci([r["metrics"].get(key, np.nan) * scale for r in rs]) for rs in groups.values()]
        ax.bar(range(len(stats)), [s[0] for s in stats], yerr=[0 if np.isnan(s[1]) else s[1] for s in stats],
               capsize=3, color="#4c72b0")
        ax.set_xticks(range(len(stats)), labels, fontsize=6, rotation=30, ha="right")
        ax.set_title(title)
    fig.tight_layout()
    path = out / "ablation_bars.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
