"""Does the constraint bind? One row per (run, iteration) of what the tightener saw and what CPO did.

From each training run's ``metrics.csv``: the training violation statistic the tightener reads
(``safety/violation_rate``), its margin m_k, the effective limit d_k = delta_v - m_k, the gap c and CPO's step
(case, multiplier nu, accepted, KL). The constraint is *active* in an iteration when it shaped the step: a
recovery (case 0) or skipped (-1) step, or a positive nu (:func:`quasinav.safe.constraint_active`; in cases 1
and 2 with nu = 0 the constraint cuts the trust region but the TRPO step already satisfies it).

The training loop logs the same flag every iteration as ``safety/constraint_active``
(:func:`quasinav.safe.constraint_active`).
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from quasinav.analysis.confidence import format_mean_ci
from quasinav.evaluation.figures import save_figure, violation_figure
from quasinav.safe import constraint_active
from quasinav.training.run_logger import read_metrics

__all__ = ["COLUMNS", "binding_rows", "write_binding", "plot_binding", "binding_summary", "paired_against",
           "write_safety_report"]

PAIRED_METRICS = (("violation_rate", "held-out violations (% of steps)", 100.0),
                  ("violation_episodes", "episodes with a violation (%)", 100.0),
                  ("success_rate", "success (%)", 100.0),
                  ("energy_per_progress_m", "energy (J per m of progress)", 1.0))

COLUMNS = ["scenario", "tightening", "variant", "seed", "iteration", "train_violation_rate", "margin", "limit",
           "constraint_active", "cpo_case", "nu", "gap", "accepted", "kl", "frames"]
_SOURCES = {"train_violation_rate": "safety/violation_rate", "margin": "safety/margin", "limit": "safety/limit",
            "cpo_case": "cpo/case", "nu": "cpo/nu", "gap": "safety/gap", "accepted": "cpo/accepted", "kl": "cpo/kl"}


def binding_rows(run_dirs) -> list[dict]:
    """The :data:`COLUMNS` rows of every CPO-family run in ``run_dirs`` (runs without ``cpo/case`` are skipped)."""
    rows, seen = [], {}
    for run_dir in map(Path, run_dirs):
        series = read_metrics(run_dir / "metrics.csv")
        if "cpo/case" not in series:
            continue
        cfg = OmegaConf.load(run_dir / "config.yaml")
        variant = _variant(cfg.ablation, cfg.algo.route_margin_deg)
        key = (cfg.scenario.name, cfg.tightening.kind, variant, int(cfg.seed))
        if seen.setdefault(key, run_dir) != run_dir:
            raise ValueError(f"{seen[key]} and {run_dir} are both {key}: keep one of them")
        by_step = {key: dict(series[source]) for key, source in _SOURCES.items()}
        iterations = dict(series["train/iteration"])
        for step, iteration in sorted(iterations.items()):
            row = dict(scenario=cfg.scenario.name, tightening=cfg.tightening.kind, variant=variant,
                       seed=int(cfg.seed),
                       iteration=int(iteration), frames=step, **{k: v[step] for k, v in by_step.items()})
            row["constraint_active"] = int(constraint_active(row["cpo_case"], row["nu"]))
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
    """Training violation rate against iteration, mean over seeds, one line per tightener (and variant, where
    not ``full``) and one panel per scenario, with each line's mean effective limit dashed."""
    panels: dict[str, dict] = defaultdict(dict)
    grouped = defaultdict(lambda: defaultdict(list))
    for r in rows:
        grouped[(r["scenario"], _label(r["tightening"], r["variant"]))][r["iteration"]].append((r["train_violation_rate"], r["limit"]))
    for (scenario, tightening), by_iteration in sorted(grouped.items()):
        its = sorted(by_iteration)
        rate = np.array([np.mean([v for v, _ in by_iteration[i]]) for i in its])
        limit = np.array([np.mean([lim for _, lim in by_iteration[i]]) for i in its])
        panels[scenario][tightening] = (np.array(its), rate, limit)
    return save_figure(violation_figure(dict(panels)), path)


def _variant(ablation: str, route_margin_deg: float) -> str:
    """What else than the tightener tells runs apart: the ablation, or the route margin where it was overridden."""
    if ablation != "full" or route_margin_deg == 0:
        return ablation
    return f"route_margin_deg={route_margin_deg:g}"


def _label(tightening: str, variant: str) -> str:
    return tightening if variant == "full" else f"{tightening} ({variant})"


def binding_summary(rows, after: int = 5) -> list[dict]:
    """Per (scenario, tightener): the share of iterations after ``after`` with the constraint active, and the
    training violation rate and effective limit over those iterations (mean over seeds and iterations)."""
    groups = defaultdict(list)
    for r in rows:
        if r["iteration"] > after:
            groups[(r["scenario"], _label(r["tightening"], r["variant"]))].append(r)
    return [dict(scenario=scenario, tightening=label, seeds=len({r["seed"] for r in rs}),
                 active_share=float(np.mean([r["constraint_active"] for r in rs])),
                 train_violation_rate=float(np.mean([r["train_violation_rate"] for r in rs])),
                 limit=float(np.mean([r["limit"] for r in rs])))
            for (scenario, label), rs in sorted(groups.items())]


def paired_against(runs, baseline: str = "none") -> list[dict]:
    """Held-out differences ``tightener - baseline`` per scenario and variant, paired by seed (the same held-out
    episodes) within the same variant (ablation and route margin), for each of :data:`PAIRED_METRICS`; ``runs`` as
    :func:`~quasinav.analysis.aggregate.load_runs` gives them."""
    by_key = {}
    for r in runs:
        c = r["config"]
        key = (c["scenario.name"], _variant(c["ablation"], c["algo.route_margin_deg"]), c["tightening.kind"], c["seed"])
        if key in by_key:
            raise ValueError(f"two evaluated runs of {key}: keep one of them")
        by_key[key] = r["metrics"]
    out = []
    for scenario, ablation, tightening in sorted({(s, a, t) for s, a, t, _ in by_key if t != baseline}):
        seeds = sorted(seed for s, a, t, seed in by_key if (s, a, t) == (scenario, ablation, tightening)
                       and (scenario, ablation, baseline, seed) in by_key)
        row = dict(scenario=scenario, tightening=_label(tightening, ablation), seeds=len(seeds))
        for metric, _, scale in PAIRED_METRICS:
            row[metric] = [scale * (_num(by_key[(scenario, ablation, tightening, s)][metric])
                                    - _num(by_key[(scenario, ablation, baseline, s)][metric])) for s in seeds]
        out.append(row)
    return out


def _num(value) -> float:
    return float("nan") if value is None else float(value)


def write_safety_report(rows, runs, path, command: str, machine: str) -> Path:
    """``binding.md``: the binding summary and the paired held-out differences against ``none``."""
    lines = ["# Does the constraint bind, and does tightening help?", "", f"Command: `{command}`",
             f"Machine: {machine}; training in the twin, held-out evaluation in PyBullet on the same episodes for "
             "every run of a scenario and seed.", "",
             "## Binding (training iterations after the fifth)", "",
             "| scenario | tightening | seeds | constraint active | train violation rate | effective limit |",
             "|---|---|---|---|---|---|"]
    for r in binding_summary(rows):
        lines.append(f"| {r['scenario']} | {r['tightening']} | {r['seeds']} | {100 * r['active_share']:.0f}% | "
                     f"{100 * r['train_violation_rate']:.2f}% | {100 * r['limit']:.2f}% |")
    lines += ["", "## Held-out differences against `tightening=none` of the same variant (paired by seed; mean ± 95% "
              "t-interval)", "",
              "| scenario | tightening | " + " | ".join(label for _, label, _ in PAIRED_METRICS) + " |",
              "|---|---|" + "---|" * len(PAIRED_METRICS)]
    for r in paired_against(runs):
        cells = [format_mean_ci(r[metric], 2 if scale == 100.0 else 1) for metric, _, scale in PAIRED_METRICS]
        lines.append(f"| {r['scenario']} | {r['tightening']} | " + " | ".join(cells) + " |")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path
