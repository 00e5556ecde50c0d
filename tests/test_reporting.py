"""Statistics, metrics.csv logging, episode metrics and the aggregation into results tables."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from omegaconf import OmegaConf

from quasinav.analysis.aggregate import (ADDED_SETTINGS, evaluations, group_runs, load_runs, parse_selection,
                                         setting_of)
from quasinav.cli.aggregate import main as aggregate_main
from quasinav.config.compose import compose_config
from quasinav.evaluation.records import read_json, write_json
from quasinav.evaluation.episode_metrics import (
    Episode,
    episode_metrics,
    route_agreement,
    summarise,
    uphill_energy_share,
)
from quasinav.planning import oracle_plan
from quasinav.training.run_logger import RunLogger, read_metrics
from quasinav.analysis.confidence import format_mean_ci, mean_ci
from quasinav.terrain import make_scenario, plane_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_mean_ci_matches_scipy_interval():
    x = [0.8, 0.9, 0.85, 0.7, 0.95]
    m, h, n = mean_ci(x)
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
    assert (m, n) == (pytest.approx(np.mean(x)), 5) and h == pytest.approx((hi - lo) / 2)
    assert math.isnan(mean_ci([1.0])[1]) and mean_ci([])[2] == 0
    assert format_mean_ci([5.0]) == "5.0 (n=1)" and format_mean_ci([float("nan")]) == "n/a"


def test_run_logger_writes_csv_and_appends_on_resume(tmp_path):
    cfg = compose_config("train", ["logger=csv"])
    with RunLogger(cfg, tmp_path) as log:
        log.log({"train/a": 1.0, "train/b": float("nan")}, step=10)
    with RunLogger(cfg, tmp_path, resume=True) as log:
        log.log({"train/a": 2.0}, step=20)
    assert read_metrics(tmp_path / "metrics.csv") == {"train/a": [(10, 1.0), (20, 2.0)]}
    with RunLogger(compose_config("train", ["logger=none"]), tmp_path / "none") as log:
        log.log({"train/a": 1.0}, step=1)
    assert not (tmp_path / "none" / "metrics.csv").exists()


def test_wandb_logger_disabled_mode_runs_without_network(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "disabled")
    cfg = compose_config("train", ["logger=wandb"])
    with RunLogger(cfg, tmp_path) as log:
        log.log({"train/a": 1.0}, step=1)
        assert log.wandb_run is not None
    assert read_metrics(tmp_path / "metrics.csv") == {"train/a": [(1, 1.0)]}


def _densify(points, step=0.25):
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(out)


def test_episode_metrics_price_the_oracle_with_the_energy_of_a_hand_checked_straight_route(level_energy_per_metre):
    # level grass (Crr 0.07), start and goal on grid nodes 10 m apart along a grid row: the oracle drives straight
    per_metre = level_energy_per_metre(0.07)
    start, goal = np.array([-4.875, 0.125]), np.array([5.125, 0.125])
    sc = plane_scenario(soil="grass", start=tuple(start), goal=tuple(goal))
    assert sc.terrain.xy_of(*sc.terrain.cell_of(*start)) == pytest.approx(start)  # on a node: no snapping
    plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)  # the maps hold Crr in float32: rel=1e-6 below
    assert plan.length == pytest.approx(10.0) and plan.energy == pytest.approx(10.0 * per_metre, rel=1e-6)

    def metrics(*corners):
        pos = _densify(np.array(corners))
        step_energy = per_metre * np.linalg.norm(np.diff(pos, axis=0), axis=-1)
        return episode_metrics(sc, Episode(pos, step_energy, np.zeros(len(pos) - 1), True, 0), plan, cost_limit=0.05)

    straight = metrics(start, goal)
    assert straight["oracle_energy_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert straight["energy_per_straight_m"] == pytest.approx(per_metre, rel=1e-6)
    assert straight["route_agreement"] == 1.0 and straight["success"] == 1.0 and straight["uphill_energy_share"] == 0.0
    detour = metrics(start, (start + goal) / 2 + (0.0, 5.0), goal)  # two legs of 5 * sqrt(2) m
    assert detour["oracle_energy_ratio"] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert detour["route_agreement"] < 0.5


def test_the_straight_route_over_the_hill_spends_more_of_its_energy_uphill_than_the_oracle():
    sc = make_scenario("hill", seed=0)
    plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
    straight = _densify(np.array([sc.start, sc.goal]))
    assert route_agreement(straight, plan.waypoints) < 0.5
    assert uphill_energy_share(sc, straight) > uphill_energy_share(sc, plan.waypoints)


def test_episode_metrics_success_needs_safety_and_summary_weights_steps():
    sc = make_scenario("hill", seed=0)
    plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
    pos = _densify(plan.waypoints)
    unsafe = np.zeros(len(pos) - 1)
    unsafe[:10] = 1.0
    m = episode_metrics(sc, Episode(pos, np.ones(len(pos) - 1), unsafe, True, 0), plan, cost_limit=0.01)
    assert m["reached"] == 1.0 and m["success"] == 0.0 and m["violation_episode"] == 1.0
    s = summarise([m, dict(m, violation_rate=0.0, steps=3 * m["steps"], success=1.0)])
    assert s["success_rate"] == 0.5
    assert s["violation_rate"] == pytest.approx(m["violation_rate"] / 4)
    with pytest.raises(ValueError, match="T\\+1 positions"):
        Episode(pos, np.ones(3), np.zeros(3), True, 0)


def test_energy_per_progress_pools_episodes_and_ignores_backward_progress():
    sc = make_scenario("hill", seed=0)
    plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
    pos = _densify(plan.waypoints)
    reached = episode_metrics(sc, Episode(pos, np.full(len(pos) - 1, 2.0), np.zeros(len(pos) - 1), True, 0),
                              plan, cost_limit=0.05)
    away = np.array([sc.start, np.add(sc.start, (-1.0, 0.0))])  # the goal lies at +x
    backwards = episode_metrics(sc, Episode(away, np.array([50.0]), np.zeros(1), False, 4), plan, cost_limit=0.05)
    assert reached["progress_m"] == pytest.approx(np.linalg.norm(np.subtract(sc.goal, pos[0])), abs=1.0)
    assert backwards["progress_m"] < 0
    pooled = summarise([reached, backwards])["energy_per_progress_m"]
    assert pooled == pytest.approx((reached["energy_J"] + 50.0) / reached["progress_m"])
    assert np.isnan(summarise([backwards])["energy_per_progress_m"])


def _fake_run(root, overrides, seed, success, energy, violation, evaluations=("train",), frames=30):
    """A training run directory as quasinav-train leaves it: config.yaml, checkpoints/, metrics.csv, and an
    eval.json per name in ``evaluations`` ("train": its own; a time stamp: a quasinav-eval re-evaluation)."""
    run = root / f"{'_'.join(overrides) or 'default'}_seed{seed}"
    (run / "checkpoints").mkdir(parents=True)
    cfg = compose_config("train", [*overrides, f"seed={seed}"])
    OmegaConf.save(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), run / "config.yaml")
    (run / "metrics.csv").write_text("step,key,value\n" + "".join(
        f"{s},train/success_rate,{success * s / 30}\n" for s in (10, 20, 30)))
    metrics = dict(success_rate=success, energy_per_straight_m=energy, energy_per_travelled_m=energy * 0.9,
                   energy_per_progress_m=energy * 1.2, oracle_energy_ratio=1.1, violation_rate=violation,
                   violation_episodes=0.1, uphill_energy_share=0.5, spearman_d_oracle=0.9)
    for k, name in enumerate(evaluations):
        record = dict(scenario=cfg.scenario.name.value, algo=cfg.algo.name.value, ablation=cfg.ablation, seed=seed,
                      backend="pybullet", episodes=4 + k, frames=frames, metrics=metrics)
        write_json(run / "eval.json" if name == "train" else run / "eval" / name / "eval.json", record)
    return run


def test_aggregate_writes_tables_with_cis_and_figures(tmp_path, capsys):
    for seed, (succ, energy) in enumerate([(0.9, 140.0), (0.8, 150.0)]):
        _fake_run(tmp_path / "sweep", [], seed, succ, energy, 0.02)
        _fake_run(tmp_path / "sweep", ["ablation=no_tightening"], seed, succ - 0.1, energy + 5, 0.05)
    assert len(load_runs(tmp_path / "sweep")) == 4
    aggregate_main(["--in", str(tmp_path / "sweep"), "--out", str(tmp_path / "results")])
    table = (tmp_path / "results" / "table_ablations.md").read_text()
    half = mean_ci([90.0, 80.0])[1]
    assert f"85.0 ± {half:.1f} (n=2)" in table and "| quasinav (ablation=no_tightening) | 4 × pybullet |" in table
    assert "4 runs, seeds [0, 1]; 30 training frames per run; run on CPU unrecorded: 4" in table
    assert "| paper's full | 94.7 | 142.6 | 2.1 |" in table and "| paper's no_tightening | 89.1 |" in table
    assert "paper's no_embedding" not in table  # only the configurations the runs have
    summary = (tmp_path / "results" / "table_summary.md").read_text()
    assert f"| quasinav (ablation=full) | 85 ± {half:.0f} (n=2) / 1.10 ± 0.00 (n=2) |" in summary
    for name in ("table_methods.md", "table_methods.csv", "ablation_bars.png", "curves_train_success_rate.png"):
        assert (tmp_path / "results" / name).stat().st_size > 0
    with pytest.raises(FileNotFoundError, match="no evaluated training run"):
        load_runs(tmp_path / "results")


def test_runs_differing_in_any_setting_are_separate_variants_named_by_it(tmp_path):
    for seed in (0, 1):
        for kind in ("none", "ucb"):
            _fake_run(tmp_path, ["experiment=smoke", f"tightening={kind}"], seed, 0.5, 100.0, 0.0)
    _fake_run(tmp_path, ["experiment=smoke", "tightening=ucb", "algo.hidden=64", "iterations=7"], 0, 0.5, 100.0, 0.0)
    groups = group_runs(load_runs(tmp_path))
    assert {label: len(rs) for (_, label), rs in groups.items()} == {
        "quasinav (algo.hidden=128, tightening.kind=none)": 2, "quasinav (algo.hidden=128, tightening.kind=ucb)": 2,
        "quasinav (algo.hidden=64, tightening.kind=ucb)": 1}
    # the same settings and seed twice would count one seed twice
    _fake_run(tmp_path / "again", ["experiment=smoke", "tightening=none", "iterations=9"], 0, 0.5, 100.0, 0.0)
    with pytest.raises(ValueError, match="same settings and seed"):
        group_runs(load_runs(tmp_path))


def test_a_run_made_before_a_setting_existed_counts_as_that_settings_default(tmp_path):
    """Archived runs lack the settings added since; each added setting's default does what they did, so they join
    the new runs at that default and stay apart from the new runs that change it."""
    old = _fake_run(tmp_path / "archived", [], 0, 0.5, 100.0, 0.0)
    config = OmegaConf.load(old / "config.yaml")
    for key in ADDED_SETTINGS:
        group, name = key.split(".")
        del config[group][name]
    OmegaConf.save(config, old / "config.yaml")
    _fake_run(tmp_path / "new", [], 1, 0.5, 100.0, 0.0)
    _fake_run(tmp_path / "new", ["algo.pursuit_turn_gain=1.0"], 0, 0.5, 100.0, 0.0)
    groups = group_runs(load_runs(tmp_path))
    assert {label: sorted(r["config"]["seed"] for r in rs) for (_, label), rs in groups.items()} == {
        "quasinav (algo.pursuit_turn_gain=2.0)": [0, 1], "quasinav (algo.pursuit_turn_gain=1.0)": [0]}
    selected = load_runs(tmp_path, select={"algo.pursuit_turn_gain": "2.0", "algo.route_interpolate": "false"})
    assert sorted(Path(r["run_dir"]).parent.name for r in selected) == ["archived", "new"]
    assert setting_of(selected[0]["config"], "algo.no_such_key") == "unset"


def test_the_latest_evaluation_of_a_run_counts_unless_one_is_chosen(tmp_path):
    run = _fake_run(tmp_path, [], 0, 0.5, 100.0, 0.0, evaluations=("train", "20260101-000000", "20260102-000000"))
    assert list(evaluations(run)) == ["train", "20260101-000000", "20260102-000000"]
    assert [(r["evaluation"], r["episodes"]) for r in load_runs(tmp_path)] == [("20260102-000000", 6)]
    assert load_runs(tmp_path, "train")[0]["episodes"] == 4
    assert load_runs(tmp_path, "20260101-000000")[0]["episodes"] == 5
    with pytest.raises(FileNotFoundError, match="has no evaluation '2099'"):
        load_runs(tmp_path, "2099")
    # resumed after its re-evaluations: its own final evaluation is of the more-trained policy
    resumed = _fake_run(tmp_path / "resumed", [], 0, 0.5, 100.0, 0.0, evaluations=("20260101-000000",))
    write_json(resumed / "eval.json", dict(read_json(resumed / "eval" / "20260101-000000" / "eval.json"),
                                           frames=60, episodes=9))
    assert load_runs(tmp_path / "resumed")[0]["evaluation"] == "train"


def test_runs_of_several_sweeps_fill_one_table_and_a_selection_keeps_one_method(tmp_path):
    """Table II reuses Table I's QuasiNav runs: another preset with the same settings is the same variant, and
    --select keeps only the method asked for."""
    _fake_run(tmp_path / "table2", ["experiment=table2", "ablation=no_tightening"], 0, 0.5, 100.0, 0.0)
    _fake_run(tmp_path / "table1", ["experiment=table1", "ablation=no_tightening"], 1, 0.7, 90.0, 0.0)
    _fake_run(tmp_path / "table1", ["experiment=table1", "ablation=no_tightening", "algo=cpo"], 0, 0.1, 99.0, 0.0)
    both = [tmp_path / "table2", tmp_path / "table1", tmp_path / "table1"]  # a folder named twice counts once
    assert len(load_runs(both)) == 3
    runs = load_runs(both, select={"algo.name": "quasinav"})
    assert sorted(r["config"]["seed"] for r in runs) == [0, 1]
    groups = group_runs(runs)
    assert list(groups) == [("hill", "quasinav")] and len(groups["hill", "quasinav"]) == 2
    with pytest.raises(FileNotFoundError, match="with algo.name=ppo"):
        load_runs(both, select={"algo.name": "ppo"})
    aggregate_main(["--in", str(tmp_path / "table2"), str(tmp_path / "table1"), "--select", "algo.name=quasinav",
                    "--out", str(tmp_path / "results")])
    assert "(n=2)" in (tmp_path / "results" / "table_ablations.md").read_text()


def test_bad_selection_and_archiving_several_sweeps_are_refused(tmp_path, capsys):
    assert parse_selection(["algo.name=cpo", "seed=2"]) == {"algo.name": "cpo", "seed": "2"}
    with pytest.raises(ValueError, match="'algo.name': expected KEY=VALUE"):
        parse_selection(["algo.name"])
    _fake_run(tmp_path / "a", [], 0, 0.5, 100.0, 0.0)
    _fake_run(tmp_path / "b", [], 1, 0.5, 100.0, 0.0)
    out = ["--out", str(tmp_path / "out")]
    with pytest.raises(SystemExit):
        aggregate_main(["--in", str(tmp_path / "a"), *out, "--select", "algo.name="])
    assert "'algo.name=': expected KEY=VALUE" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        aggregate_main(["--in", str(tmp_path / "a"), str(tmp_path / "b"), *out, "--archive", str(tmp_path / "arch")])
    assert "give a single --in" in capsys.readouterr().err
    assert not (tmp_path / "arch").exists() and not (tmp_path / "out").exists()


def _trajectory_script():
    spec = importlib.util.spec_from_file_location("trajectory_figure", ROOT / "scripts" / "trajectory_figure.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def _recorded_episode(run, positions, energy=500.0):
    write_json(run / "episodes" / "0.json", dict(index=0, row=dict(energy_J=energy, success=1.0, oracle_energy_J=400.0),
                                                  positions=positions, oracle_waypoints=[[0.0, 0.0], [5.0, 5.0]]))


def test_trajectory_figure_draws_each_methods_recorded_episode_and_refuses_mismatched_episodes(tmp_path, capsys):
    script = _trajectory_script()
    for kind in ("none", "ucb"):
        for seed in (0, 1):
            run = _fake_run(tmp_path / "sweep", [f"tightening={kind}"], seed, 0.5, 100.0, 0.0)
            _recorded_episode(run, [[0.0, 0.0], [1.0, 2.0 + seed]])
    out = tmp_path / "fig4.png"
    script.main(["--in", str(tmp_path / "sweep"), "--seed", "1", "--out", str(out)])
    assert out.stat().st_size > 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "trajectory_figure_methods: 2"
    with pytest.raises(SystemExit, match="1.json not found"):
        script.main(["--in", str(tmp_path / "sweep"), "--episode", "1", "--out", str(out)])
    with pytest.raises(SystemExit, match="no run of seed 7"):
        script.main(["--in", str(tmp_path / "sweep"), "--seed", "7", "--out", str(out)])
    other = _fake_run(tmp_path / "sweep", ["tightening=ucb", "scenario.eval_map_offset=5000"], 1, 0.5, 100.0, 0.0)
    _recorded_episode(other, [[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(SystemExit, match="drove another episode 0"):
        script.main(["--in", str(tmp_path / "sweep"), "--seed", "1", "--out", str(out)])
