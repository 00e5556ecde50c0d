"""The driving-gap breakdown: each energy term integrated from positions, against hand-priced motions."""

import math

import numpy as np
import pytest

from quasinav.analysis.driving_gap import TERMS, driven_terms, episode_gap, route_terms
from quasinav.costs import EnergyModel
from quasinav.terrain import plane_scenario

C, ROBOT = EnergyModel().config, EnergyModel().robot


def test_straight_drive_on_the_flat_prices_each_term_by_hand():
    sc = plane_scenario(soil="grass")
    crr = float(sc.terrain.rolling_resistance[0, 0])
    v, dt, n = 0.5, 0.1, 80
    xy = np.column_stack([-4 + v * dt * np.arange(n + 1), np.zeros(n + 1)])
    t = driven_terms(sc, xy, dt)
    T = n * dt
    assert t["time_s"] == pytest.approx(T) and t["length_m"] == pytest.approx(v * T)
    assert t["base"] == pytest.approx(C.p_base * T)
    assert t["speed_losses"] == pytest.approx(C.k_v * v**2 * T)
    assert t["terrain"] == pytest.approx(ROBOT.mass * C.g * crr * v * T / C.eta, rel=1e-6)
    assert t["turning"] == pytest.approx(0.0, abs=1e-9) and t["stopped_s"] == 0.0
    # the only acceleration: from rest to v in the first step
    assert t["acceleration"] == pytest.approx(ROBOT.mass * (v / dt) * v / C.eta * dt)


def test_climbing_costs_m_g_dz_over_eta_and_standing_still_costs_only_base_power():
    slope = 0.1
    sc = plane_scenario(gradient=(slope, 0.0))
    crr = float(sc.terrain.rolling_resistance[0, 0])
    xy = np.column_stack([np.linspace(-4, 4, 101), np.zeros(101)])
    t = driven_terms(sc, xy, 0.1)
    dz = 8 * slope
    assert t["terrain"] == pytest.approx(ROBOT.mass * C.g * (crr * 8 + dz) / C.eta, rel=1e-3)
    still = driven_terms(sc, np.zeros((51, 2)), 0.1)
    assert still["base"] == pytest.approx(C.p_base * 5.0) and still["stopped_s"] == pytest.approx(5.0)
    assert all(still[k] == pytest.approx(0.0, abs=1e-9) for k in TERMS if k != "base")


def test_a_quarter_circle_turn_costs_the_scrub_of_its_heading_change():
    sc = plane_scenario()
    mu = float(sc.terrain.friction[0, 0])
    a = np.linspace(0, math.pi / 2, 201)
    xy = np.column_stack([3 * np.cos(a) - 3, 3 * np.sin(a)])
    t = driven_terms(sc, xy, 0.1)
    # omega integrates to the heading change (the first step's turn is not seen: one step of 200)
    expected = mu * ROBOT.mass * C.g * (ROBOT.wheelbase / 2) * (math.pi / 2) / C.eta
    assert t["turning"] == pytest.approx(expected, rel=0.02)


def test_route_terms_match_the_energy_models_segment_energy():
    sc = plane_scenario(gradient=(0.05, 0.0), soil="gravel")
    waypoints = np.array([[-4.0, 0.0], [0.0, 0.0], [0.0, 3.0]])
    r = route_terms(sc, waypoints)
    crr = float(sc.terrain.rolling_resistance[0, 0])
    model = EnergyModel()
    expected = model.segment_energy(4.0, 4 * 0.05, crr) + model.segment_energy(3.0, 0.0, crr)
    assert sum(r[k] for k in TERMS) == pytest.approx(expected, rel=1e-6)
    assert r["acceleration"] == r["turning"] == 0.0
    # at another speed only base power x time and the speed losses change: P_base / v + k_v v per metre
    fast = route_terms(sc, waypoints, speed=1.0)
    assert fast["terrain"] == pytest.approx(r["terrain"], rel=1e-9)
    assert fast["time_s"] == pytest.approx(r["time_s"] * model.config.nominal_speed, rel=1e-9)
    assert fast["base"] + fast["speed_losses"] == pytest.approx(
        (model.config.p_base / 1.0 + model.config.k_v * 1.0) * fast["length_m"], rel=1e-9)
    with pytest.raises(ValueError, match="speed must be > 0 m/s, got 0"):
        route_terms(sc, waypoints, speed=0)


def test_episode_gap_reads_an_episode_record():
    sc = plane_scenario()
    record = dict(positions=[[-4.0, 0.0], [-3.9, 0.0], [-3.8, 0.0]], oracle_waypoints=[[-4.0, 0.0], [-3.8, 0.0]],
                  row=dict(energy_J=20.0, oracle_energy_J=18.0, reached=1.0))
    gap = episode_gap(sc, record, 0.1)
    assert gap["reached"] and gap["measured_J"] == 20.0
    assert gap["driven"]["length_m"] == pytest.approx(0.2) and gap["oracle"]["length_m"] == pytest.approx(0.2)
    assert "margin" not in gap  # no planner margin, no margin route


def test_episode_gap_prices_the_margin_route_between_the_episodes_ends():
    from quasinav.planning import margin_plan
    from quasinav.terrain import make_scenario

    sc = make_scenario("hill", seed=0)
    route = margin_plan(sc, sc.start, sc.goal, 0.0).waypoints
    record = dict(positions=[list(sc.start), list(sc.goal)], oracle_waypoints=route[1:-1].tolist(),
                  row=dict(energy_J=1.0, oracle_energy_J=1.0, reached=1.0))
    gap = episode_gap(sc, record, 0.1, margin_deg=5.0)
    expected = route_terms(sc, margin_plan(sc, sc.start, route[-2], 5.0).waypoints)
    assert gap["margin"] == pytest.approx(expected)
    assert sum(gap["margin"][k] for k in TERMS) > sum(gap["oracle"][k] for k in TERMS)  # the margin detours


def test_script_reports_a_smoke_runs_episodes(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from quasinav.config.compose import compose_config
    from quasinav.training.loop import run

    cfg = compose_config("train", ["experiment=smoke", "logger=none", "algo=pursuit", "algo.route=oracle",
                                   "algo.route_margin_deg=5", "eval.max_steps=600", "eval.episodes=1"])
    run(cfg, tmp_path / "run")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "scripts" / "driving_gap.py"), "--run", str(tmp_path / "run"),
                          "--out", str(tmp_path / "gap.md")], capture_output=True, text=True, cwd=root)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("driven_over_oracle_energy: ")
    report = (tmp_path / "gap.md").read_text()
    assert "| turning |" in report and "| term | driven (J) | margin route (J) | oracle route (J) |" in report


def test_driving_along_the_grain_is_priced_with_the_direction_factor():
    from quasinav.terrain import make_scenario

    sc = make_scenario("directional", seed=0)
    x0, x1 = sc.terrain.extent[0] + 2, sc.terrain.extent[1] - 2
    xy = np.column_stack([np.linspace(x0, x1, 201), np.full(201, 1.0)])
    dt = 0.1
    mid = (xy[:-1] + xy[1:]) / 2
    crr = sc.effective_crr(mid[:, 0], mid[:, 1], np.zeros(len(mid)))  # heading east
    assert not np.allclose(crr, sc.terrain.sample(sc.terrain.rolling_resistance, mid[:, 0], mid[:, 1]))
    z = sc.terrain.height_at(xy[:, 0], xy[:, 1])
    dx, dz = np.diff(xy[:, 0]), np.diff(z)
    pitch, v = np.arctan2(dz, dx), np.hypot(dx, dz) / dt
    by_hand = np.sum(np.maximum(ROBOT.mass * C.g * (crr * np.cos(pitch) + np.sin(pitch)) * v, 0) / C.eta) * dt
    assert driven_terms(sc, xy, dt)["terrain"] == pytest.approx(by_hand, rel=1e-9)


def test_a_switch_to_reversing_is_not_a_turn():
    sc = plane_scenario()
    x = np.concatenate([np.linspace(-2, 0, 21), np.linspace(0, -2, 21)[1:]])
    t = driven_terms(sc, np.column_stack([x, np.zeros_like(x)]), 0.1)
    assert t["turning"] == pytest.approx(0.0, abs=1e-9)


def test_energy_breakdown_splits_each_methods_reached_episodes_in_units_of_the_optimum(tmp_path, capsys):
    """A run that drove its oracle's straight route at the nominal speed spends the optimum (total 1, no turning);
    a run that reached no goal is left out, named."""
    import importlib.util
    from pathlib import Path

    from omegaconf import OmegaConf

    from quasinav.config.compose import compose_config
    from quasinav.evaluation.records import write_json

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("energy_breakdown", root / "scripts" / "energy_breakdown.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    line = np.column_stack([np.linspace(-10.0, -2.0, 101), np.full(101, -12.0)])  # 8 m at 0.8 m/s, 10 Hz
    for algo, reached in (("quasinav", 1.0), ("ppo", 0.0)):
        run = tmp_path / "sweep" / algo
        run.mkdir(parents=True)
        cfg = compose_config("train", [f"algo={algo}", "scenario=undulating"])
        OmegaConf.save(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), run / "config.yaml")
        (run / "metrics.csv").write_text("step,key,value\n")
        write_json(run / "eval.json", dict(backend="pybullet", episodes=1, frames=1, metrics={}, per_episode=[]))
        write_json(run / "episodes" / "0.json", dict(index=0, map_seed=1000, positions=line.tolist(),
                                                     oracle_waypoints=line[::20].tolist(),
                                                     row=dict(energy_J=1.0, oracle_energy_J=1.0, reached=reached)))
    out = tmp_path / "breakdown.png"
    script.main(["--in", str(tmp_path / "sweep"), "--out", str(out)])
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed[-1] == "energy_breakdown_methods: 1" and "ppo" in printed[0] and "left out" in printed[0]
    row = next(r for r in out.with_suffix(".md").read_text().splitlines() if r.startswith("| quasinav"))
    oracle = next(r for r in out.with_suffix(".md").read_text().splitlines() if r.startswith("| grid-optimal"))
    driven, optimum = ({term: float(c) for term, c in zip([*TERMS, "total"], r.strip("|").split("|")[1:])}
                       for r in (row, oracle))
    assert optimum["total"] == pytest.approx(1.0, abs=1e-3) and optimum["turning"] == optimum["acceleration"] == 0
    # the same line at the same speed: the same time and speed losses, no turning; it starts from rest
    assert driven["base"] == pytest.approx(optimum["base"], rel=0.01) and driven["turning"] == 0.0
    assert driven["speed_losses"] == pytest.approx(optimum["speed_losses"], rel=0.01) and driven["acceleration"] > 0
    assert 1.0 < driven["total"] < 1.1
    assert out.stat().st_size > 0
