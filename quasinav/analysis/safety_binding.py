"""Does the constraint bind? One row per (run, iteration) of what the tightener saw and what CPO did.

From each training run's ``metrics.csv``: the training violation statistic the tightener reads
(``safety/violation_rate``), its margin m_k, the effective limit d_k = delta_v - m_k, the gap c and CPO's step
(case, accepted, KL). The constraint is *active* in an iteration when it shaped the step: CPO's dual took a case
other than 3 or 4 (3, 4: the whole trust region is feasible, so CPO took the plain TRPO step; 0: recovery;
1, 2: the constraint cuts the trust region; -1: violated with no cost gradient).

The training loop logs the same flag every iteration as ``safety/constraint_active``
(:func:`quasinav.safe.constraint_active`).
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from quasinav.evaluation.figures import save_figure, violation_figure
from quasinav.safe import constraint_active
from quasinav.training.run_logger import read_metrics

__all__ = ["COLUMNS", "binding_rows", "write_binding", "plot_binding"]

COLUMNS = ["scenario", "tightening", "ablation", "seed", "iteration", "train_violation_rate", "margin", "limit",
           "constraint_active", "cpo_case", "gap", "accepted", "kl", "frames"]
_SOURCES = {"train_violation_rate": "safety/violation_rate", "margin": "safety/margin", "limit": "safety/limit",
            "cpo_case": "cpo/case", "gap": "safety/gap", "accepted": "cpo/accepted", "kl": "cpo/kl"}


def binding_rows(run_dirs) -> list[dict]:
    """The :data:`COLUMNS` rows of every CPO-family run in ``run_dirs`` (runs without ``cpo/case`` are skipped)."""
    rows = []
    for run_dir in map(Path, run_dirs):
        series = read_metrics(run_dir / "metrics.csv")
        if "cpo/case" not in series:
            continue
        cfg = OmegaConf.load(run_dir / "config.yaml")
        by_step = {key: dict(series[source]) for key, source in _SOURCES.items()}
        iterations = dict(series["train/iteration"])
        for step, iteration in sorted(iterations.items()):
            row = dict(scenario=cfg.scenario.name, tightening=cfg.tightening.kind, ablation=cfg.ablation,
                       seed=int(cfg.seed),
                       iteration=int(iteration), frames=step, **{k: v[step] for k, v in by_step.items()})
            row["constraint_active"] = int(constraint_active(row["cpo_case"]))
            rows.append(row)
    return rows


def write_binding(rows, path) -> Path:
    """Write ``rows`` as ``binding.csv`` (columns :data:`COLUMNS`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return path


def plot_binding(rows, path) -> Path:
    """Training violation rate against iteration, mean over seeds, one line per tightener (and ablation, where
    not ``full``) and one panel per scenario, with each line's mean effective limit dashed."""
    panels: dict[str, dict] = defaultdict(dict)
    grouped = defaultdict(lambda: defaultdict(list))
    for r in rows:
        label = r["tightening"] if r["ablation"] == "full" else f"{r['tightening']} ({r['ablation']})"
        grouped[(r["scenario"], label)][r["iteration"]].append((r["train_violation_rate"], r["limit"]))
    for (scenario, tightening), by_iteration in sorted(grouped.items()):
        its = sorted(by_iteration)
        rate = np.array([np.mean([v for v, _ in by_iteration[i]]) for i in its])
        limit = np.array([np.mean([lim for _, lim in by_iteration[i]]) for i in its])
        panels[scenario][tightening] = (np.array(its), rate, limit)
    return save_figure(violation_figure(dict(panels)), path)
