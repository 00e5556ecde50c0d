"""The README's results tables, rendered from the committed tables' csv files (``quasinav-aggregate``'s
``table_methods.csv``), so the numbers the README shows are regenerated, never typed.

A block is the text between ``<!-- NAME -->`` and ``<!-- /NAME -->`` in the README; ``scripts/readme_tables.py``
rewrites every block (or, with ``--check``, fails where one differs from its csv).

>>> cell({"success_rate": (82.5, 7.96, 4), "oracle_energy_ratio": (1.264, 0.04, 4)},
...      (("success_rate", 0), ("oracle_energy_ratio", 2)))
'82 ± 8 / 1.26 ± 0.04'
>>> cell({"success_rate": (6.25, 11.9, 4), "oracle_energy_ratio": (1.22, 0.21, 2)},
...      (("success_rate", 0), ("oracle_energy_ratio", 2)))
'6 ± 12 / 1.22 ± 0.21 (2 of 4 seeds reached)'
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Block", "read_cells", "cell", "render", "replace_blocks", "TABLE1", "TABLE2", "BLOCKS"]

SCENARIOS = ("undulating", "hill", "directional")


@dataclass(frozen=True)
class Block:
    """One README table: which csv, which of its variants as rows, which metrics in each cell."""

    name: str  # the marker: <!-- name --> ... <!-- /name -->
    csv: str  # path of a table_methods.csv, relative to the repository root
    rows: tuple[tuple[str, str, str], ...]  # (variant label in the csv, shown name, second column)
    second_column: str  # the second column's title, e.g. "reads"
    metrics: tuple[tuple[str, int], ...]  # (metric key, digits), joined by " / " in each cell
    cell_title: str  # what each scenario column holds, e.g. "success / energy ratio"
    first_column: str = "method"  # the first column's title


def read_cells(path) -> dict[tuple[str, str], dict[str, tuple[float, float, int]]]:
    """``{(variant, scenario): {metric: (mean, ci95 half-width, n seeds)}}`` from a ``table_methods.csv``."""
    cells: dict[tuple[str, str], dict[str, tuple[float, float, int]]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            cells.setdefault((row["method"], row["scenario"]), {})[row["metric"]] = (
                float(row["mean"]), float(row["ci95_half_width"]), int(row["n_seeds"]))
    return cells


def _number(mean: float, half: float, n: int, digits: int) -> str:
    if n == 0 or math.isnan(mean):
        return "n/a"
    return f"{mean:.{digits}f}" if n == 1 or math.isnan(half) else f"{mean:.{digits}f} ± {half:.{digits}f}"


def cell(values: dict[str, tuple[float, float, int]], metrics) -> str:
    """The metrics of one variant and scenario, ``" / "``-joined, noting when a later metric has fewer seeds
    than the first (e.g. an energy ratio over reached episodes, where some seeds reached none)."""
    if all(n == 0 for _, _, n in values.values()):  # the variant has no run of this scenario
        return "not run"
    shown = [_number(*values.get(key, (math.nan, math.nan, 0)), digits) for key, digits in metrics]
    n_first = values.get(metrics[0][0], (0, 0, 0))[2]
    fewer = [values[key][2] for key, _ in metrics[1:] if key in values and 0 < values[key][2] < n_first]
    note = f" ({min(fewer)} of {n_first} seeds reached)" if fewer else ""
    return " / ".join(shown) + note


def render(block: Block, root=".") -> str:
    """The markdown table of ``block``, one row per listed variant, one column per scenario."""
    cells = read_cells(Path(root) / block.csv)
    missing = [label for label, _, _ in block.rows if not any(key[0] == label for key in cells)]
    if missing:
        raise ValueError(f"{block.csv} has no variant {', '.join(map(repr, missing))} (block {block.name!r}): "
                         f"its variants are named differently now; update quasinav.analysis.readme_tables")
    lines = [f"| {block.first_column} | {block.second_column} | "
             + " | ".join(f"{sc}: {block.cell_title}" for sc in SCENARIOS) + " |",
             "|---|---|" + "---|" * len(SCENARIOS)]
    for label, shown, second in block.rows:
        lines.append(f"| {shown} | {second} | "
                     + " | ".join(cell(cells.get((label, sc), {}), block.metrics) for sc in SCENARIOS) + " |")
    return "\n".join(lines)


def replace_blocks(text: str, blocks, root=".") -> str:
    """``text`` with every block's content replaced by :func:`render`; each marker stands on a line of its own, and
    a missing one is an error."""
    for block in blocks:
        pattern = re.compile(rf"^(<!-- {block.name} -->\n)(?:.*?\n)?(<!-- /{block.name} -->)$", re.M | re.S)
        if not pattern.search(text):
            raise ValueError(f"no '<!-- {block.name} -->' ... '<!-- /{block.name} -->' markers in the README")
        table = render(block, root)
        text = pattern.sub(lambda m: m.group(1) + table + "\n" + m.group(2), text)
    return text


SUCCESS_ENERGY = (("success_rate", 0), ("oracle_energy_ratio", 2))

TABLE1 = Block(
    name="table1", csv="results/tables/table1/table_methods.csv", second_column="reads",
    cell_title="success / energy ratio", metrics=SUCCESS_ENERGY,
    rows=(("quasinav (algo.route=learned)", "`quasinav`", "map, terrain from the map"),
          ("ganav_style (algo.route=class_cost)", "`ganav_style`", "map, soils"),
          ("htron_style (algo.route=none)", "`htron_style`", "onboard"),
          ("cpo (algo.route=none)", "`cpo`", "onboard"),
          ("terp_style (algo.route=none)", "`terp_style`", "onboard + patch"),
          ("qrl (algo.route=none)", "`qrl`", "onboard"),
          ("ppo_lag (algo.route=none)", "`ppo_lag`", "onboard"),
          ("ppo (algo.route=none)", "`ppo`", "onboard"),
          ("pursuit (algo.route=oracle)", "oracle route + pursuit", "map, soils, energy"),
          ("pursuit (algo.route=distance)", "shortest safe path + pursuit", "map"),
          ("pursuit (algo.route=none)", "straight line + pursuit", "goal"),
          ("random (algo.route=none)", "`random`", "nothing")))

TABLE2 = Block(
    name="table2", csv="results/tables/table2/table_methods.csv", first_column="configuration",
    second_column="what changes",
    cell_title="success / energy ratio / unsafe steps (%)",
    metrics=(*SUCCESS_ENERGY, ("violation_rate", 1)),
    rows=(("quasinav (ablation=full)", "`full`", "QuasiNav as defined: learned routes, CPO, PI tightening"),
          ("quasinav (ablation=no_embedding)", "`no_embedding`", "no quasimetric anywhere: plain critics, no shaping, no route"),
          ("quasinav (ablation=no_tightening)", "`no_tightening`", "the raw limit, no tightening"),
          ("quasinav (ablation=route_distance)", "`route_distance`", "routes by edge length"),
          ("quasinav (ablation=route_oracle)", "`route_oracle`", "routes of the true energy (privileged)"),
          ("quasinav (ablation=no_route)", "`no_route`", "the quasimetric kept, no planner (aims at the goal)"),
          ("quasinav (ablation=safe_margin)", "`safe_margin`", "`full` with routes 5 deg inside the safety limits (Table I's setting)")))

BLOCKS = (TABLE1, TABLE2)
