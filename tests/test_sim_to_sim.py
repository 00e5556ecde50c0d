"""The twin against the PyBullet Husky: the calibration trials and the scripted oracle-following episodes agree.

Tolerances (the measured gaps are in results/twin_calibration.md and results/sim_to_sim.md):
speed-step RMS 0.05 m/s; climbable or not at 3 deg either side of the twin's traction limit; on each
scenario's seed-0 map without rocks, the same outcome, violation-step shares within 3 points and energy
within ENERGY_TOLERANCE (measured on 2026-12-12: undulating -14.5 %, hill -9.0 %, directional -2.3 %). The
twin is optimistic where PyBullet's skid-steer Husky turns hard on a slope: it loses grip and rolls back for
seconds (episode starts with a heading error), which the twin does not model. Rocks are left out here
because the twin models no contacts: at a rock PyBullet's robot may scrape past or wedge
(results/sim_to_sim.md reports the scenarios with and without their rocks).
"""

import math

import pytest
import torch

from quasinav.envs import HuskyTerrainEnv
from quasinav.validation.twin_calibration import SPEED_SCHEDULE, climb_progress, step_response
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.envs.kinematics import TwinConstants
from quasinav.validation.sim_to_sim import scripted_episode_metrics
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.terrain import SCENARIO_NAMES, SOILS, make_scenario, soil_index


def pybullet(sc):
    return HuskyTerrainEnv(sc, max_steps=10_000)


def twin(sc):
    return TwinTerrainEnv(sc, max_steps=10_000)


def test_speed_steps_agree():
    pb, tw = step_response(pybullet, SPEED_SCHEDULE, mu=2.0), step_response(twin, SPEED_SCHEDULE, mu=2.0)
    assert (pb[:, 0] - tw[:, 0]).pow(2).mean().sqrt() < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["mud", "asphalt"])
def test_climbable_slopes_agree(soil):
    mu = SOILS[soil_index(soil)].mu
    limit = math.degrees(math.atan(TwinConstants().traction_scale * mu))
    for slope, climbs in ((limit - 3, True), (limit + 3, False)):
        for make in (pybullet, twin):
            assert (climb_progress(make, slope, mu) >= 0.5) == climbs, (make.__name__, slope)


ENERGY_TOLERANCE = {"undulating": 0.20, "hill": 0.15, "directional": 0.10}


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_oracle_pursuit_agrees(name):
    sc = make_scenario(name, seed=0, n_rocks=0)
    metrics = {}
    for make in (pybullet, twin):
        env = make(sc)
        td = env.reset()
        metrics[make.__name__] = scripted_episode_metrics(env, OraclePursuitPolicy.plan(env, td), td)
        env.close()
    pb, tw = metrics["pybullet"], metrics["twin"]
    assert torch.equal(pb["success"], tw["success"]) and torch.equal(pb["failure_reason"], tw["failure_reason"])
    assert (tw["energy"] / pb["energy"] - 1).abs().item() < ENERGY_TOLERANCE[name]
    share = {k: m["unsafe_steps"].item() / m["steps"].item() for k, m in metrics.items()}
    assert abs(share["pybullet"] - share["twin"]) < 0.03
