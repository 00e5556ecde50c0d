"""Turn training runs into results tables (mean ± 95% CI over seeds) and figures.

A training run is a directory holding ``config.yaml`` and ``checkpoints/`` (what ``quasinav-train`` writes);
``quasinav-aggregate --in <dir> --out results/<name>`` takes every run below ``--in``. Each run counts once,
with one of its evaluations: its own final ``eval.json`` (``"train"``) or a re-evaluation by
``quasinav-eval`` (``eval/<time>/eval.json``, named by its time); by default the latest, i.e. that of the
most-trained policy and, among those, the most recent re-evaluation. A re-evaluation of the pairs driven
backwards (``eval.reverse=true``) counts only where it is asked for (``"reverse"``).

Runs are grouped by scenario and by every setting of ``config.yaml`` that differs between the runs, the
seed and the resume-insensitive keys (:data:`~quasinav.config.compose.RESUME_INSENSITIVE`) aside, so only
runs that differ in nothing but their seed are averaged. The seed is the unit of replication: episodes are
averaged within a run first. A variant is named by its algorithm and the fewest differing settings that
tell it from the others, e.g. ``quasinav (tightening.kind=ucb)``.
"""

from __future__ import annotations

import csv
import logging
import os
import platform
import shutil
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from quasinav.analysis.confidence import format_mean_ci, mean_ci
from quasinav.analysis.paper_numbers import PAPER_NAMES, PAPER_TABLE1, PAPER_TABLE2
from quasinav.config.compose import RESUME_INSENSITIVE, flatten
from quasinav.evaluation.figures import bars_figure, learning_curves_figure, save_figure, success_violation_figure
from quasinav.evaluation.records import dumps, read_json
from quasinav.training.provenance import PROVENANCE
from quasinav.training.run_logger import read_metrics

__all__ = ["find_runs", "archive_runs", "ARCHIVED", "evaluations", "load_runs", "parse_selection", "group_runs", "runs_of_seed",
           "setting_of", "ADDED_SETTINGS",
           "write_tables",
           "write_runs_csv", "run_wall_s", "variant_settings", "plot_learning_curves", "plot_ablation_bars", "plot_success_vs_violation"]

log = logging.getLogger(__name__)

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
    ("oracle_uphill_energy_share", "Uphill share of energy, grid-optimal route (same episodes)", 1.0),
    ("spearman_d_oracle", "Spearman(d, oracle cost)", 1.0),
    ("spearman_route_oracle", "Spearman(route cost, oracle cost)", 1.0),
]
SCENARIO_KEY = "scenario.name"
UNSET = "unset"  # a key one run's config.yaml lacks (written before the key existed)


def find_runs(root) -> list[Path]:
    """The training run directories below ``root`` (``root`` itself included), sorted: those with a
    ``config.yaml`` and a ``checkpoints/`` folder or a ``metrics.csv`` (an archived run, without checkpoints:
    :func:`archive_runs`)."""
    return sorted(p.parent for p in Path(root).rglob("config.yaml")
                  if (p.parent / "checkpoints").is_dir() or (p.parent / "metrics.csv").is_file())


ARCHIVED = ("config.yaml", "metrics.csv", "eval.json", "provenance.json", ".hydra/overrides.yaml")


def archive_runs(root, out) -> list[Path]:
    """Copy every run below ``root`` to the same relative place below ``out``, keeping only what the tables are
    made from (:data:`ARCHIVED` and each re-evaluation's ``eval/<time>/eval.json``; no checkpoints, episodes or
    figures), so a sweep's record can be committed and its tables regenerated from it."""
    root, out = Path(root), Path(out)
    copied = []
    for run_dir in find_runs(root):
        target = out / run_dir.relative_to(root)
        for name in [*ARCHIVED, *(str(p.relative_to(run_dir)) for p in run_dir.glob("eval/*/eval.json"))]:
            if (run_dir / name).is_file():
                (target / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(run_dir / name, target / name)
        copied.append(target)
    return copied


def evaluations(run_dir) -> dict[str, Path]:
    """A run's ``eval.json`` files by name: ``"train"`` (its own, at the end of training), then each
    ``quasinav-eval`` re-evaluation by its time stamp, oldest first."""
    run_dir = Path(run_dir)
    found = {"train": run_dir / "eval.json"} if (run_dir / "eval.json").is_file() else {}
    found.update((p.parent.name, p) for p in sorted(run_dir.glob("eval/*/eval.json")))
    return found


def _chosen_evaluation(run_dir: Path, evaluation: str) -> tuple[str, dict] | None:
    found = evaluations(run_dir)
    if evaluation not in ("latest", "reverse"):
        if evaluation not in found:
            raise FileNotFoundError(f"{run_dir} has no evaluation {evaluation!r} (it has: {', '.join(found)})")
        return evaluation, read_json(found[evaluation])
    wanted = evaluation == "reverse"  # "latest" takes only the evaluations of the held-out pairs as drawn, A -> B
    records = [(name, record) for name, path in found.items()
               if bool((record := read_json(path)).get("reverse", False)) == wanted]
    # the most-trained policy first (a run resumed after a re-evaluation), then the most recent evaluation
    return max(records, key=lambda item: (item[1].get("frames", 0), list(found).index(item[0])), default=None)


def parse_selection(items) -> dict[str, str]:
    """``["algo.name=quasinav", ...]`` -> ``{"algo.name": "quasinav", ...}`` (the ``--select`` options)."""
    selection = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not (sep and key and value):
            raise ValueError(f"--select {item!r}: expected KEY=VALUE, e.g. algo.name=quasinav")
        selection[key] = value
    return selection


def _runs_once(roots) -> list[Path]:
    """The runs below each of ``roots`` in order, each once (folders may overlap), as the roots name them."""
    seen, run_dirs = set(), []
    for root in roots:
        for run_dir in find_runs(root):
            if run_dir.resolve() not in seen:
                seen.add(run_dir.resolve())
                run_dirs.append(run_dir)
    return run_dirs


def load_runs(roots, evaluation: str = "latest", select: dict[str, str] | None = None) -> list[dict]:
    """One record per training run below ``roots`` (a folder or several): the chosen evaluation's ``eval.json``
    plus ``run_dir``, ``evaluation`` (its name, see :func:`evaluations`), ``config`` (the run's flattened
    ``config.yaml``) and ``provenance`` (its ``provenance.json``, ``None`` for runs made before it existed).

    ``evaluation``: ``"latest"`` (of the held-out pairs as drawn, A -> B), ``"reverse"`` (the latest
    ``eval.reverse`` re-evaluation, B -> A), ``"train"`` or a re-evaluation's time stamp (every run must have it).
    ``select``: keep only the runs whose flattened config has these values, e.g. ``{"algo.name": "quasinav"}``
    (to reuse one method's runs of another sweep). Runs without any evaluation (stopped early) are left out with
    a warning.

    >>> load_runs(["results/runs/table2", "results/runs/table1"], select={"algo.name": "quasinav"})  # doctest: +SKIP
    """
    roots = [roots] if isinstance(roots, (str, os.PathLike)) else list(roots)
    select = select or {}
    runs = []
    for run_dir in _runs_once(roots):
        config = flatten(OmegaConf.load(run_dir / "config.yaml"))
        if any(setting_of(config, key) != value for key, value in select.items()):
            continue
        chosen = _chosen_evaluation(run_dir, evaluation)
        if chosen is None:
            log.warning("%s has no %sevaluation: left out", run_dir, "reverse " if evaluation == "reverse" else "")
            continue
        name, record = chosen
        provenance = run_dir / PROVENANCE
        runs.append(dict(record, run_dir=str(run_dir), evaluation=name, config=config,
                         provenance=read_json(provenance) if provenance.is_file() else None))
    if not runs:
        where = ", ".join(str(r) for r in roots) + "".join(f" with {k}={v}" for k, v in select.items())
        raise FileNotFoundError(f"no evaluated training run (config.yaml, checkpoints/, eval.json) below {where}")
    return runs


RUN_COLUMNS = ("scenario", "algo", "ablation", "tightening", "seed", "episodes", "backend", "frames", "wall_s",
               "git_sha", "cpu", "evaluation", "run_dir")


def run_wall_s(run: dict) -> float:
    """A run's wall time: its ``provenance.json`` (training + evaluation) where it has one, else the training
    iterations' logged collect and update times plus the evaluation's wall time (start-up excluded)."""
    if run["provenance"] is not None:
        return float(run["provenance"]["wall_s"])
    path = Path(run["run_dir"]) / "metrics.csv"
    metrics = read_metrics(path) if path.is_file() else {}
    train = sum(v for key in ("time/collect_s", "time/update_s") for _, v in metrics.get(key, []))
    return train + float(run.get("wall_time_s", 0.0))


def write_runs_csv(runs, path) -> Path:
    """One row per run (:data:`RUN_COLUMNS`, then every metric of its evaluation), sorted by scenario, algorithm,
    ablation and seed; ``git_sha`` and ``cpu`` (model and torch's kernel capability) from its ``provenance.json``
    (``unrecorded`` for runs made before it recorded them)."""
    path = Path(path)
    metrics = sorted({k for r in runs for k in r["metrics"]})
    rows = []
    for r in runs:
        c = r["config"]
        p = r["provenance"] or {}
        sha = p.get("git_sha", "unrecorded")
        cpu = _cpu_text(p) or "unrecorded"
        rows.append([c[SCENARIO_KEY], c["algo.name"], c["ablation"], c.get("tightening.kind", UNSET), c["seed"],
                     r["episodes"], r["backend"], r.get("frames", 0), f"{run_wall_s(r):.1f}", sha, cpu, r["evaluation"],
                     r["run_dir"], *(_text(r["metrics"].get(k)) for k in metrics)])
    rows.sort(key=lambda row: tuple(str(v) for v in row[:5]))
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows([[*RUN_COLUMNS, *metrics], *rows])
    return path


def _cpu_text(provenance: dict) -> str | None:
    """``"AMD EPYC (AVX2)"``: the CPU model and torch's kernel capability a run's ``provenance.json`` records
    (``None`` for runs made before it recorded them)."""
    return f"{provenance['cpu']} ({provenance['cpu_capability']})" if "cpu" in provenance else None


def _text(value) -> str:
    return value if isinstance(value, str) else dumps(value)


# a run's replicate and the name of the preset that launched it: neither makes a variant (a preset's settings do)
LABEL_KEYS = ("seed", "experiment")


# settings added after runs were made and archived, each with the value that does what runs without it did
ADDED_SETTINGS = {"algo.route_interpolate": "false", "algo.pursuit_turn_gain": "2.0", "algo.route_straighten": "0.0",
                  "algo.pursuit_speed": "0.8"}


def setting_of(config: dict, key: str) -> str:
    """One setting of a run's flattened config as the tables and ``--select`` spell it (``true``, ``2.0``), the
    :data:`ADDED_SETTINGS` default where the run predates the setting, :data:`UNSET` where it has no such key."""
    return _text(config[key]) if key in config else ADDED_SETTINGS.get(key, UNSET)


def variant_settings(run: dict) -> dict[str, str]:
    """The settings that make a variant: all of config.yaml but :data:`LABEL_KEYS` and the resume-insensitive
    keys, with :data:`ADDED_SETTINGS` filled in where a run predates them. Runs of two presets with the same
    settings are one variant, so one sweep's runs can serve another's table."""
    settings = {k: _text(v) for k, v in run["config"].items()
                if k not in LABEL_KEYS and k.split(".")[0] not in RESUME_INSENSITIVE}
    return {**settings, **{k: v for k, v in ADDED_SETTINGS.items() if k not in settings}}


def _distinguishing(keys: list[str], variants: set[tuple]) -> list[int]:
    """Indices of the fewest ``keys``, greedily in config order, whose values tell all ``variants`` apart."""
    shown: list[int] = []
    for i in range(len(keys)):
        before = {tuple(v[j] for j in shown) for v in variants}
        if len({tuple(v[j] for j in [*shown, i]) for v in variants}) > len(before):
            shown.append(i)
    return shown


def group_runs(runs) -> dict[tuple[str, str], list[dict]]:
    """``{(scenario, variant label): runs}``, the quasinav variants first; refuses two runs of one variant
    and seed (they would count as two seeds)."""
    settings = [variant_settings(r) for r in runs]
    keys = [k for k in dict.fromkeys(k for s in settings for k in s)
            if k != SCENARIO_KEY and len({s.get(k, UNSET) for s in settings}) > 1]
    variants = [tuple(s.get(k, UNSET) for k in keys) for s in settings]
    shown = [i for i in _distinguishing(keys, set(variants)) if keys[i] != "algo.name"]
    groups: dict[tuple[str, str], list[dict]] = {}
    seen: dict[tuple, str] = {}
    for run, s, variant in zip(runs, settings, variants):
        scenario, algo = s[SCENARIO_KEY], s["algo.name"]
        twin = seen.setdefault((scenario, variant, run["config"]["seed"]), run["run_dir"])
        if twin != run["run_dir"]:
            raise ValueError(f"{twin} and {run['run_dir']} have the same settings and seed: keep one of them")
        details = ", ".join(f"{keys[i]}={variant[i]}" for i in shown)
        groups.setdefault((scenario, f"{algo} ({details})" if details else algo), []).append(run)
    return dict(sorted(groups.items(), key=lambda item: (item[0][0], not item[0][1].startswith("quasinav"),
                                                         item[0][1])))


def runs_of_seed(runs, seed: int) -> dict[str, dict[str, dict]]:
    """``{scenario: {variant label: run}}``: each variant's run of ``seed`` (as :func:`group_runs` groups and
    names them), for the figures that draw one run per method."""
    out: dict[str, dict[str, dict]] = {}
    for (scenario, label), rs in group_runs(runs).items():
        seeded = [r for r in rs if int(r["config"]["seed"]) == seed]
        if seeded:
            out.setdefault(scenario, {})[label] = seeded[0]
    return out


def _provenance_line(runs) -> str:
    """Seeds, training frames per run (range and median of the runs that train) and the CPUs the runs ran on
    (from their ``provenance.json``), for a table's header."""
    seeds = sorted({int(r["config"]["seed"]) for r in runs})
    frames = np.array([int(r.get("frames", 0)) for r in runs])
    trained = frames[frames > 0]
    if not trained.size:
        frame_text = "no training"
    elif trained.min() == trained.max():
        frame_text = f"{trained.min():,} training frames per run"
    else:
        frame_text = (f"{trained.min():,}-{trained.max():,} training frames per run "
                      f"(median {int(np.median(trained)):,})")
    if trained.size < frames.size:
        frame_text += f", {frames.size - trained.size} run(s) training nothing"
    cpus: dict[str, int] = {}
    for r in runs:
        cpu = _cpu_text(r["provenance"] or {}) or "CPU unrecorded"
        cpus[cpu] = cpus.get(cpu, 0) + 1
    return (f"{len(runs)} runs, seeds {seeds}; {frame_text}; run on "
            + ", ".join(f"{cpu}: {n}" for cpu, n in sorted(cpus.items())))


def _evaluated(rs) -> str:
    """``"10 × pybullet"``: the episodes and backend of each run's evaluation (all distinct ones)."""
    return ", ".join(sorted({f"{r['episodes']} × {r['backend']}" for r in rs}))


def write_tables(runs, out: Path, command: str) -> list[Path]:
    """Write the Table I layout (metrics x methods, scenarios as columns), its one-line-per-method summary
    (success / energy ratio) and the Table II layout (configurations x success/energy/safety) as markdown and csv;
    returns the written paths."""
    groups = group_runs(runs)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = list(dict.fromkeys(k[0] for k in groups))
    variants = list(dict.fromkeys(k[1] for k in groups))
    algos = list(dict.fromkeys(str(r["config"]["algo.name"]) for r in runs))
    header = [
        f"Command: `{command}`",
        f"Tabulated on {platform.machine()}, {os.cpu_count()} cores, {platform.system()}; {_provenance_line(runs)}; "
        f"evaluations used: {', '.join(sorted({r['evaluation'] for r in runs}))} "
        f"(\"train\": the run's own, a time: a quasinav-eval re-evaluation).",
        "Variants: runs grouped by every config.yaml setting that differs between them (seed and "
        f"{', '.join(RESUME_INSENSITIVE)} aside), named by the settings that tell them apart.",
        "Cells: mean ± 95% Student-t half-width over seeds (n = number of seeds); each seed's value is the mean "
        "over its held-out episodes (episodes × backend per run in the Evaluation row/column).",
        "",
    ]
    md = ["# Method comparison (paper Table I layout)", "", *header,
          "| metric | method | " + " | ".join(scenarios) + " |", "|---|---|" + "---|" * len(scenarios)]
    md += [f"| Evaluation | {v} | " + " | ".join(_evaluated(groups.get((sc, v), [])) or "n/a" for sc in scenarios)
           + " |" for v in variants]
    rows_csv = [["metric", "method", "scenario", "mean", "ci95_half_width", "n_seeds", "evaluation"]]
    for key, title, scale in TABLE_METRICS:
        for variant in variants:
            cells = []
            for sc in scenarios:
                rs = groups.get((sc, variant), [])
                vals = [r["metrics"].get(key, np.nan) * scale for r in rs]
                cells.append(format_mean_ci(vals, digits=2 if scale == 1.0 and key != "energy_per_straight_m" else 1))
                rows_csv.append([key, variant, sc, *mean_ci(vals), _evaluated(rs)])
            md.append(f"| {title} | {variant} | " + " | ".join(cells) + " |")
        for algo in algos:  # the paper's reported number for each of its methods we ran
            reported = PAPER_TABLE1.get(key, {}).get(algo)
            if reported is not None:
                md.append(f"| {title} | paper's {PAPER_NAMES[algo]} (reported) | "
                          + " | ".join(f"{reported[sc]:.1f}" if sc in reported else "n/a" for sc in scenarios) + " |")
    if any(a in PAPER_NAMES for a in algos):
        md += ["", "The paper's rows are its Table I as reported (quasinav.analysis.paper_numbers), quoted beside ours, "
               "not reproduced: its energy per metre does not say which metre (ours: per straight-line metre)."]
    paths = [out / "table_methods.md", out / "table_methods.csv"]
    paths[0].write_text("\n".join(md) + "\n")
    with open(paths[1], "w", newline="") as f:
        csv.writer(f).writerows(rows_csv)

    summary = ["# Summary: success (%) / energy over the grid-optimal energy (episodes that reached)", "", *header,
               "| method | " + " | ".join(scenarios) + " |", "|---|" + "---|" * len(scenarios)]
    for variant in variants:
        cells = []
        for sc in scenarios:
            rs = groups.get((sc, variant), [])
            cells.append("n/a" if not rs else " / ".join(
                format_mean_ci([r["metrics"].get(k, np.nan) * scale for r in rs], digits=digits)
                for k, scale, digits in (("success_rate", 100.0, 0), ("oracle_energy_ratio", 1.0, 2))))
        summary.append(f"| {variant} | " + " | ".join(cells) + " |")
    paths.append(out / "table_summary.md")
    paths[-1].write_text("\n".join(summary) + "\n")

    # energy per metre of progress: per straight-line metre would rank a policy that fails early as frugal
    ablation_cols = [("success_rate", "Success Rate (%)", 100.0, 1),
                     ("energy_per_progress_m", "Energy (J per m of progress)", 1.0, 1),
                     ("oracle_energy_ratio", "Energy / grid-optimal (reached)", 1.0, 2),
                     ("violation_rate", "Safety Violations (%)", 100.0, 1)]
    md2 = ["# Ablations (paper Table II layout)", "", *header]
    for sc in scenarios:
        md2 += [f"## {sc}", "", "| configuration | Evaluation | " + " | ".join(c[1] for c in ablation_cols) + " |",
                "|---|---|" + "---|" * len(ablation_cols)]
        for (s, variant), rs in groups.items():
            if s == sc:
                md2.append(f"| {variant} | {_evaluated(rs)} | " + " | ".join(
                    format_mean_ci([r["metrics"].get(k, np.nan) * scale for r in rs], digits)
                    for k, _, scale, digits in ablation_cols) + " |")
        md2.append("")
    ours = {str(r["config"]["ablation"]) for r in runs if r["config"]["algo.name"] == "quasinav"}
    reported = [a for a in PAPER_TABLE2 if a in ours]  # the paper's ablations are of QuasiNav
    if reported:
        md2 += ["## The paper's Table II (reported, quoted, not reproduced)", "",
                "One row per configuration over all of its scenarios; its J/m does not say which metre.", "",
                "| configuration | Success Rate (%) | Energy (J/m) | Safety Violations (%) |", "|---|---|---|---|"]
        md2 += [f"| paper's {a} | " + " | ".join(f"{v:.1f}" for v in PAPER_TABLE2[a].values()) + " |"
                for a in reported]
        md2.append("")
    paths.append(out / "table_ablations.md")
    paths[-1].write_text("\n".join(md2))
    return paths


def plot_learning_curves(runs, out: Path, key: str = "train/success_rate") -> Path:
    """Mean ± one std across seeds of ``key`` against training frames, one panel per scenario."""
    panels: dict[str, dict] = {}
    for (sc, variant), rs in group_runs(runs).items():
        paths = [Path(r["run_dir"]) / "metrics.csv" for r in rs]
        curves = [c for c in (read_metrics(p).get(key, []) for p in paths if p.is_file()) if c]
        if curves:
            length = min(len(c) for c in curves)
            steps = np.array([step for step, _ in curves[0][:length]])
            values = np.array([[value for _, value in c[:length]] for c in curves])
            panels.setdefault(sc, {})[variant] = (steps, values)
    return save_figure(learning_curves_figure(panels, key), out / f"curves_{key.replace('/', '_')}.png")


def plot_success_vs_violation(runs, out: Path) -> Path:
    """Held-out success against unsafe steps per variant (mean ± 95% CI over seeds), one panel per scenario, with
    the cost limit the runs trained under (when they share one)."""
    panels: dict[str, dict] = {}
    for (sc, variant), rs in group_runs(runs).items():
        x, dx, _ = mean_ci([100.0 * r["metrics"].get("violation_rate", np.nan) for r in rs])
        y, dy, _ = mean_ci([100.0 * r["metrics"].get("success_rate", np.nan) for r in rs])
        panels.setdefault(sc, {})[variant] = (x, dx, y, dy)
    limits = {r["config"].get("algo.cost_limit") for r in runs}
    limit = 100.0 * float(limits.pop()) if len(limits) == 1 else None
    return save_figure(success_violation_figure(panels, limit), out / "success_vs_violation.png")


def plot_ablation_bars(runs, out: Path) -> Path:
    """Bars with 95% CIs of success, energy per metre of progress and violations per configuration."""
    groups = group_runs(runs)
    cols = [("success_rate", "success (%)", 100.0), ("energy_per_progress_m", "J per m of progress", 1.0),
            ("violation_rate", "violations (% steps)", 100.0)]
    labels = [f"{s}\n{variant}" for s, variant in groups]
    columns = [(title, [mean_ci([r["metrics"].get(key, np.nan) * scale for r in rs])[:2] for rs in groups.values()])
               for key, title, scale in cols]
    return save_figure(bars_figure(labels, columns), out / "ablation_bars.png")
