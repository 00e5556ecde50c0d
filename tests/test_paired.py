"""Paired held-out comparisons (quasinav.analysis.paired) and scripts/paired_comparison.py."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from omegaconf import OmegaConf

from quasinav.analysis.aggregate import load_runs
from quasinav.analysis.paired import bootstrap_interval, episodes_by_seed, paired_difference, same_straight_line
from quasinav.config.compose import compose_config
from quasinav.evaluation.records import write_json

ROOT = Path(__file__).resolve().parents[1]


def _ep(oracle, **metrics):
    return dict(oracle_energy_J=oracle, **metrics)


def test_differences_are_per_seed_means_of_episode_pairs_with_a_t_interval_over_seeds():
    a = {0: [_ep(1, success=1.0), _ep(2, success=1.0)], 1: [_ep(3, success=0.0)], 2: [_ep(4, success=1.0)]}
    b = {0: [_ep(1, success=0.0), _ep(2, success=1.0)], 1: [_ep(3, success=0.0)], 2: [_ep(4, success=0.0)],
         7: [_ep(9, success=1.0)]}  # a seed only b has is left out
    d = paired_difference(a, b, "success", scale=100.0)
    seed_means = np.array([50.0, 0.0, 100.0])
    assert d["seeds"] == 3 and d["episodes"] == 4
    assert d["mean"] == pytest.approx(seed_means.mean())
    assert d["half"] == pytest.approx(4.302653 * seed_means.std(ddof=1) / math.sqrt(3), rel=1e-5)  # t(0.975, 2)
    assert d["boot_lo"] >= 0.0 and d["boot_hi"] <= 100.0 and d["boot_lo"] < d["mean"] < d["boot_hi"]


def test_only_episodes_both_sides_have_enter_a_metric():
    a = {0: [_ep(1, oracle_energy_ratio=1.1), _ep(2, oracle_energy_ratio=None), _ep(3, oracle_energy_ratio=1.0)]}
    b = {0: [_ep(1, oracle_energy_ratio=1.3), _ep(2, oracle_energy_ratio=1.2), _ep(3, oracle_energy_ratio=None)]}
    d = paired_difference(a, b, "oracle_energy_ratio")
    assert d["episodes"] == 1 and d["mean"] == pytest.approx(-0.2)
    assert math.isnan(d["half"])  # one seed: no interval


def test_episodes_of_different_terrains_are_refused():
    a = {0: [_ep(1.0, success=1.0)]}
    with pytest.raises(ValueError, match="not the same terrains"):
        paired_difference(a, {0: [_ep(1.5, success=1.0)]}, "success")
    with pytest.raises(ValueError, match="not the same terrains"):
        paired_difference(a, {0: [_ep(1.0, success=1.0)] * 2}, "success")


def test_bootstrap_is_seeded_and_covers_the_seed_means():
    groups = {0: np.array([0.0, 1.0, 2.0]), 1: np.array([5.0, 6.0])}
    assert bootstrap_interval(groups) == bootstrap_interval(groups)
    lo, hi = bootstrap_interval(groups)
    assert 0.0 <= lo < 3.25 < hi <= 6.0


def test_two_runs_of_one_seed_are_refused():
    runs = [dict(config={"seed": 0}, per_episode=[], run_dir=f"r{k}") for k in range(2)]
    with pytest.raises(ValueError, match="two runs of seed 0"):
        episodes_by_seed(runs, lambda r: True)


def test_script_compares_the_archived_runs(capsys):
    spec = importlib.util.spec_from_file_location("paired_comparison", ROOT / "scripts" / "paired_comparison.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    script.main(["--in", str(ROOT / "results" / "runs" / "fvp_check"), "--key", "algo.fvp_subsample", "--a", "5",
                 "--b", "1"])
    out = capsys.readouterr().out.strip().splitlines()
    assert "| success (points) |" in "\n".join(out)
    name, value = out[-1].split(": ")
    assert name == "oracle_energy_ratio_difference_hill" and math.isfinite(float(value))
    with pytest.raises(SystemExit, match="no run with algo.fvp_subsample=7"):
        script.main(["--in", str(ROOT / "results" / "runs" / "fvp_check"), "--key", "algo.fvp_subsample",
                     "--a", "7", "--b", "1"])


def test_script_pairs_runs_of_two_sweeps_selected_by_method(capsys, tmp_path):
    """Table II's `full` cells come from the routes sweep and its `safe_margin` cells from Table I's QuasiNav runs."""
    spec = importlib.util.spec_from_file_location("paired_comparison", ROOT / "scripts" / "paired_comparison.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    runs = ROOT / "results" / "runs"
    script.main(["--in", str(runs / "quasimetric_routes"), str(runs / "table1" / "directional"), "--select",
                 "algo.name=quasinav", "--key", "ablation", "--a", "full", "--b", "safe_margin",
                 "--out", str(tmp_path / "report.md")])
    report = (tmp_path / "report.md").read_text()
    assert "## directional: full - safe_margin" in report and "with algo.name=quasinav" in report
    assert "differ between the compared runs: algo.route_margin_deg." in report  # the experiment name is no setting
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("oracle_energy_ratio_difference_directional: ")


def _load_script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def _driven(ratio, oracle, straight=10.0):
    """An episode record that reached the goal at ``ratio`` x the grid-optimal ``oracle`` energy."""
    return dict(success=1.0, oracle_energy_ratio=ratio, oracle_energy_J=oracle, energy_J=ratio * oracle,
                energy_per_straight_m=ratio * oracle / straight)


def _run_both_ways(root, algo, seed, forward, backward):
    run = root / f"{algo}_seed{seed}"
    run.mkdir(parents=True)
    cfg = compose_config("train", [f"algo={algo}", f"seed={seed}"])
    OmegaConf.save(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), run / "config.yaml")
    (run / "metrics.csv").write_text("step,key,value\n")
    for path, episodes, reverse in ((run / "eval.json", forward, False),
                                    (run / "eval" / "20990101-000000" / "eval.json", backward, True)):
        write_json(path, dict(backend="pybullet", episodes=len(episodes), frames=30, reverse=reverse,
                              metrics={}, per_episode=episodes))
    return run


def test_a_reverse_reevaluation_counts_only_where_asked_for(tmp_path):
    _run_both_ways(tmp_path, "quasinav", 0, [_driven(1.0, 100.0)], [_driven(1.5, 80.0)])
    assert load_runs(tmp_path)[0]["evaluation"] == "train"  # though the reverse one is newer
    assert load_runs(tmp_path, "reverse")[0]["per_episode"][0]["oracle_energy_J"] == 80.0
    assert same_straight_line(_driven(1.0, 100.0), _driven(1.5, 80.0))
    assert not same_straight_line(_driven(1.0, 100.0), _driven(1.5, 80.0, straight=12.0))


def test_asymmetry_script_pairs_each_episode_with_its_reverse(tmp_path, capsys):
    script = _load_script("asymmetry")
    for seed, (back_a, back_b) in enumerate([(1.4, 1.0), (1.2, 1.2)]):
        # quasinav stays near the optimum both ways; ppo pays on the way back
        _run_both_ways(tmp_path / "runs", "quasinav", seed, [_driven(1.0, 100.0), _driven(1.1, 50.0)],
                       [_driven(1.0, 60.0), _driven(1.1, 90.0)])
        _run_both_ways(tmp_path / "runs", "ppo", seed, [_driven(1.1, 100.0), _driven(1.1, 50.0)],
                       [_driven(back_a, 60.0), _driven(back_b, 90.0)])
    script.main(["--in", str(tmp_path / "runs"), "--out", str(tmp_path / "asym.md")])
    report = (tmp_path / "asym.md").read_text()
    assert "median E*(B->A) / E*(A->B) = 1.200" in report  # 60/100 and 90/50
    ppo = next(line for line in report.splitlines() if line.startswith("| ppo |"))
    # per seed: mean of (1.4 - 1.1, 1.0 - 1.1) = 0.1 and of (1.2 - 1.1, 1.2 - 1.1) = 0.1
    assert "| +0.100 ± 0.000 |" in ppo and ppo.endswith("| 4 |")
    assert capsys.readouterr().out.strip().splitlines()[-1] == "reverse_minus_forward_ratio_quasinav_hill: 0.0000"
    _run_both_ways(tmp_path / "bad", "ppo", 0, [_driven(1.0, 100.0)], [_driven(1.0, 100.0, straight=20.0)])
    with pytest.raises(ValueError, match="same_straight_line fails"):
        script.main(["--in", str(tmp_path / "bad")])
    with pytest.raises(SystemExit, match="eval.reverse=true"):
        script.main(["--in", str(ROOT / "results" / "runs" / "fvp_check")])
