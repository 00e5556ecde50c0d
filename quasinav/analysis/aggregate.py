"""Turn a sweep's run directories into results tables (mean ± 95% CI over seeds) and figures.

Each run directory holds ``eval.json`` (written by :mod:`quasinav.evaluation.held_out`), ``metrics.csv`` and
``.hydra/``; ``quasinav-aggregate --in outputs/sweeps/<name>/<time> --out results/<name>`` finds every
``eval.json`` below ``--in``. The seed is the unit of replication: episodes are averaged within a run
first, then runs are summarised per (scenario, algo, ablation).
"""

from __future__ import annotations

import csv
import os
import platform
from collections import defaultdict
from pathlib import Path

import numpy as np

from quasinav.analysis.confidence import format_mean_ci, mean_ci
from quasinav.evaluation.records import read_json
from quasinav.evaluation.figures import bars_figure, learning_curves_figure, save_figure
from quasinav.training.run_logger import read_metrics

__all__ = ["load_runs", "write_tables", "plot_learning_curves", "plot_ablation_bars"]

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
        record = read_json(path)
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
    panels: dict[str, dict] = {}
    for (sc, algo, ablation), rs in _groups(runs).items():
        curves = [c for c in (read_metrics(Path(r["run_dir"]) / "metrics.csv").get(key, []) for r in rs) if c]
        if curves:
            length = min(len(c) for c in curves)
            steps = np.array([step for step, _ in curves[0][:length]])
            values = np.array([[value for _, value in c[:length]] for c in curves])
            panels.setdefault(sc, {})[_variant(algo, ablation)] = (steps, values)
    return save_figure(learning_curves_figure(panels, key), out / f"curves_{key.replace('/', '_')}.png")


def plot_ablation_bars(runs, out: Path) -> Path:
    """Bars with 95% CIs of success, energy per metre of progress and violations per configuration."""
    groups = _groups(runs)
    cols = [("success_rate", "success (%)", 100.0), ("energy_per_progress_m", "J per m of progress", 1.0),
            ("violation_rate", "violations (% steps)", 100.0)]
    labels = [f"{s}\n{_variant(a, b)}" for s, a, b in groups]
    columns = [(title, [mean_ci([r["metrics"].get(key, np.nan) * scale for r in rs])[:2] for rs in groups.values()])
               for key, title, scale in cols]
    return save_figure(bars_figure(labels, columns), out / "ablation_bars.png")


