"""The README's results tables (quasinav.analysis.readme_tables, scripts/readme_tables.py): rendered from the
committed csv files, never typed."""

import importlib.util
import math
from pathlib import Path

import pytest

from quasinav.analysis.readme_tables import BLOCKS, Block, cell, read_cells, render, replace_blocks
from quasinav.cli.aggregate import main as aggregate_main
from tests.test_reporting import _fake_run

ROOT = Path(__file__).resolve().parents[1]
METRICS = (("success_rate", 0), ("oracle_energy_ratio", 2))


def test_the_committed_readme_shows_what_the_committed_tables_hold():
    spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "scripts" / "readme_tables.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--check"]) == 0, "README.md's tables differ from results/tables: run scripts/readme_tables.py"
    readme = (ROOT / "README.md").read_text()
    assert "<!-- table1 -->" in readme and all(f"<!-- {b.name} -->" in readme for b in BLOCKS
                                               if (ROOT / b.csv).is_file())


def test_a_cell_drops_the_interval_of_one_seed_and_says_when_fewer_seeds_reached():
    assert cell({"success_rate": (95.0, math.nan, 1), "oracle_energy_ratio": (1.2449, math.nan, 1)}, METRICS) \
        == "95 / 1.24"
    assert cell({"success_rate": (0.0, 0.0, 4), "oracle_energy_ratio": (math.nan, math.nan, 0)}, METRICS) \
        == "0 ± 0 / n/a"
    assert cell({"success_rate": (10.0, 5.0, 5), "oracle_energy_ratio": (1.5, 0.1, 3)}, METRICS) \
        == "10 ± 5 / 1.50 ± 0.10 (3 of 5 seeds reached)"
    assert cell({"success_rate": (math.nan, math.nan, 0), "oracle_energy_ratio": (math.nan, math.nan, 0)},
                METRICS) == "not run"


def test_blocks_render_the_aggregated_csv_between_their_markers_only(tmp_path):
    for seed, success in enumerate((0.9, 0.7)):
        _fake_run(tmp_path / "sweep", [], seed, success, 140.0, 0.02)
        _fake_run(tmp_path / "sweep", ["ablation=no_tightening"], seed, success - 0.2, 150.0, 0.05)
    aggregate_main(["--in", str(tmp_path / "sweep"), "--out", str(tmp_path / "tables")])
    cells = read_cells(tmp_path / "tables" / "table_methods.csv")
    assert cells[("quasinav (ablation=full)", "hill")]["success_rate"][::2] == (pytest.approx(80.0), 2)
    block = Block(name="t", csv="tables/table_methods.csv", second_column="reads", cell_title="success / ratio",
                  metrics=METRICS, rows=(("quasinav (ablation=no_tightening)", "`no_tightening`", "map"),))
    table = render(block, tmp_path)
    assert "| `no_tightening` | map | not run | 60 ± 127 / 1.10 ± 0.00 | not run |" in table
    text = "before\n<!-- t -->\nold table\n<!-- /t -->\nafter\n"
    updated = replace_blocks(text, [block], tmp_path)
    assert updated == f"before\n<!-- t -->\n{table}\n<!-- /t -->\nafter\n"
    assert replace_blocks(updated, [block], tmp_path) == updated
    with pytest.raises(ValueError, match="no '<!-- t -->'"):
        replace_blocks("no markers here", [block], tmp_path)
    # a marker inside a line of prose is not a block's start: the prose stays
    prose = "see <!-- t -->\nKEEP THIS PROSE\n<!-- t -->\nold\n<!-- /t -->\n"
    assert replace_blocks(prose, [block], tmp_path) == f"see <!-- t -->\nKEEP THIS PROSE\n<!-- t -->\n{table}\n<!-- /t -->\n"
    assert replace_blocks("<!-- t -->\n<!-- /t -->", [block], tmp_path) == f"<!-- t -->\n{table}\n<!-- /t -->"
    renamed = Block(**{**block.__dict__, "rows": (("quasinav (ablation=renamed)", "`x`", "-"),)})
    with pytest.raises(ValueError, match="no variant 'quasinav \\(ablation=renamed\\)'"):
        render(renamed, tmp_path)
