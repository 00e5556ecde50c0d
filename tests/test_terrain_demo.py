"""Smoke test of the terrain demo entry point."""

import subprocess
import sys

from quasinav.cli.terrain_demo import main


def test_demo_writes_figures_and_prints_table(tmp_path, capsys):
    main(["--scenario", "hill", "--seed", "1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "hill" in out and "ratio" in out
    png = tmp_path / "hill_seed1.png"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_demo_cli_rejects_unknown_scenario():
    proc = subprocess.run([sys.executable, "-m", "quasinav.cli.terrain_demo", "--scenario", "mars"], capture_output=True, text=True)
    assert proc.returncode == 2 and "invalid choice: 'mars'" in proc.stderr
