"""The binding record: what the tightener saw and what CPO did, per run and iteration."""

import csv

import pytest
from omegaconf import OmegaConf

from quasinav.analysis.safety_binding import COLUMNS, binding_rows, plot_binding, write_binding
from quasinav.safe import constraint_active
from quasinav.training.run_logger import read_metrics
from quasinav.config.compose import compose_config
from quasinav.training.loop import run


@pytest.mark.parametrize("case, active", [(-1, True), (0, True), (1, True), (2, True), (3, False), (4, False)])
def test_active_means_the_constraint_shaped_the_step(case, active):
    assert constraint_active(case) is active


def test_rows_of_a_smoke_run_match_its_metrics(tmp_path):
    cfg = compose_config("train", ["experiment=smoke", "iterations=3", "tightening=ucb"])
    run(cfg, tmp_path / "run")
    rows = binding_rows([tmp_path / "run"])
    assert [r["iteration"] for r in rows] == [1, 2, 3]
    assert {r["tightening"] for r in rows} == {"ucb"} and {r["scenario"] for r in rows} == {"hill"}
    for r in rows:  # the limit is the cost limit less the margin, the active flag follows the case
        assert r["limit"] == pytest.approx(cfg.algo.cost_limit - r["margin"])
        assert r["constraint_active"] == int(r["cpo_case"] not in (3, 4))
    logged = [v for _, v in read_metrics(tmp_path / "run" / "metrics.csv")["safety/constraint_active"]]
    assert logged == [float(r["constraint_active"]) for r in rows]
    path = write_binding(rows, tmp_path / "out" / "binding.csv")
    with open(path) as f:
        assert csv.DictReader(f).fieldnames == COLUMNS
    assert plot_binding(rows, tmp_path / "out" / "fig.png").stat().st_size > 0


def test_runs_without_a_cpo_step_are_skipped(tmp_path):
    cfg = compose_config("train", ["experiment=smoke", "algo=ppo"])
    run(cfg, tmp_path / "ppo")
    assert OmegaConf.load(tmp_path / "ppo" / "config.yaml").algo.name == "ppo"
    assert binding_rows([tmp_path / "ppo"]) == []
