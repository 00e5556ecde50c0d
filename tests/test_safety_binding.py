"""The binding record: what the tightener saw and what CPO did, per run and iteration."""

import csv

import pytest
from omegaconf import OmegaConf

from quasinav.analysis.safety_binding import (COLUMNS, binding_rows, binding_summary, paired_against, plot_binding,
                                              write_binding)
from quasinav.safe import constraint_active
from quasinav.training.run_logger import read_metrics
from quasinav.config.compose import compose_config
from quasinav.training.loop import run


@pytest.mark.parametrize("case, nu, active", [(-1, 0.0, True), (0, 0.3, True), (1, 0.2, True), (2, 0.5, True),
                                              (1, 0.0, False), (2, 0.0, False), (3, 0.0, False), (4, 0.0, False)])
def test_active_means_the_constraint_shaped_the_step(case, nu, active):
    assert constraint_active(case, nu) is active


def test_rows_of_a_smoke_run_match_its_metrics(tmp_path):
    cfg = compose_config("train", ["experiment=smoke", "iterations=3", "tightening=ucb"])
    run(cfg, tmp_path / "run")
    rows = binding_rows([tmp_path / "run"])
    assert [r["iteration"] for r in rows] == [1, 2, 3]
    assert {r["tightening"] for r in rows} == {"ucb"} and {r["scenario"] for r in rows} == {"hill"}
    for r in rows:  # the limit is the cost limit less the margin, the active flag follows the case
        assert r["limit"] == pytest.approx(cfg.algo.cost_limit - r["margin"])
        assert r["constraint_active"] == int(r["cpo_case"] in (0, -1) or r["nu"] > 0)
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


def _row(tightening, seed, iteration, active, rate, variant="full"):
    return dict(scenario="hill", tightening=tightening, variant=variant, seed=seed, iteration=iteration,
                constraint_active=active, train_violation_rate=rate, limit=0.01)


def test_binding_summary_counts_only_the_iterations_after_the_fifth():
    rows = [_row("pi", 0, 5, 0, 0.9), _row("pi", 0, 6, 1, 0.04), _row("pi", 1, 7, 0, 0.02),
            _row("none", 0, 6, 1, 0.1, variant="safe_margin")]
    summary = {r["tightening"]: r for r in binding_summary(rows)}
    assert set(summary) == {"pi", "none (safe_margin)"}
    assert summary["pi"]["active_share"] == 0.5 and summary["pi"]["seeds"] == 2
    assert summary["pi"]["train_violation_rate"] == pytest.approx(0.03)


def test_paired_differences_pair_each_tightener_with_none_on_the_same_seed():
    def run_record(tightening, seed, violation, success, ablation="full"):
        return dict(config={"scenario.name": "hill", "tightening.kind": tightening, "seed": seed, "ablation": ablation,
                            "algo.route_margin_deg": 5.0 if ablation == "safe_margin" else 0.0},
                    metrics=dict(violation_rate=violation, violation_episodes=0.5, success_rate=success,
                                 energy_per_progress_m=None))
    runs = [run_record("none", 0, 0.10, 0.5), run_record("none", 1, 0.20, 0.0), run_record("pi", 0, 0.05, 0.5),
            run_record("pi", 1, 0.10, 1.0), run_record("pi", 2, 0.0, 1.0),  # seed 2 has no partner: left out
            run_record("none", 0, 0.0, 1.0, ablation="safe_margin"),  # another ablation: not a partner of pi
            run_record("pi", 0, 0.5, 1.0, ablation="safe_margin")]
    row, margin = paired_against(runs)
    assert margin["tightening"] == "pi (safe_margin)" and margin["violation_rate"] == pytest.approx([50.0])
    assert row["tightening"] == "pi" and row["seeds"] == 2
    assert row["violation_rate"] == pytest.approx([-5.0, -10.0]) and row["success_rate"] == pytest.approx([0.0, 100.0])
    assert all(v != v for v in row["energy_per_progress_m"])  # undefined stays undefined (NaN), never 0
