"""HuskyTerrainEnv physics on analytic terrain: tracking, slopes, traction, energy and every episode end."""

import math

import numpy as np
import pybullet
import pytest
import torch

from quasinav.costs import Failure
from quasinav.envs import HuskyTerrainEnv
from quasinav.terrain import plane_scenario
from quasinav.terrain import soil_index


def constant(v, w):
    return lambda td: td.set("action", torch.tensor([v, w]).expand(*td.shape, 2).clone())


def ramp(deg, soil, **kw):
    return plane_scenario(gradient=(math.tan(math.radians(deg)), 0.0), soil=soil, **kw)


def drive(scenario, v, w, steps, **settings):
    env = HuskyTerrainEnv(scenario, seed=0, **{"max_steps": 1000, **settings})
    return env.rollout(steps, constant(v, w))[0], env


def test_drives_straight_on_flat_ground():
    v, steps = 0.8, 30
    td, env = drive(plane_scenario(), v, 0.0, steps)
    pose0, pose = td["pose"][0], td["next", "pose"][-1]
    travelled = (pose[:2] - pose0[:2]).norm()
    assert abs(travelled - v * steps * env.settings.control_dt) < 0.05 * v * steps * env.settings.control_dt
    assert abs(pose[1] - pose0[1]) < 0.05  # lateral drift (m)
    assert abs(pose[3] - pose0[3]) < math.radians(1.0)  # heading change
    assert td["next", "velocity"][-10:, 0].sub(v).abs().max() < 0.05


@pytest.mark.parametrize("v, w", [(0.5, 0.5), (0.0, 1.0), (0.5, 1.0)])
def test_turns_at_the_commanded_rate(v, w):
    td, env = drive(plane_scenario(start=(0.0, 0.0), margin=0.5), v, w, 40)
    yaw = np.unwrap(td["next", "heading_history"][:, 0].numpy())
    rate = (yaw[-1] - yaw[9]) / ((len(yaw) - 10) * env.settings.control_dt)  # after 1 s of spin-up
    assert abs(rate - w) <= 0.15 * w
    assert not td["next", "done"].any()


def test_climbs_a_15_degree_grass_slope():
    td, env = drive(ramp(15, "grass", start=(-5.0, 0.0), goal=(6.5, 0.0)), 0.5, 0.0, 80)
    climbed = td["next", "pose"][-1, 0] - td["pose"][0, 0]
    assert climbed > 0.85 * 0.5 * 8.0
    assert (td["next", "failure_reason"] == Failure.NONE).all()
    assert td["next", "attitude"][:, 1].mean() == pytest.approx(math.radians(15), abs=math.radians(2))


def test_cannot_climb_a_mud_slope_steeper_than_traction():
    mu = 0.25  # mud: atan(mu) = 14 deg
    assert ramp(20, "mud").terrain.friction.max() == pytest.approx(mu)
    td, _ = drive(ramp(20, "mud", start=(-5.0, 0.0), goal=(6.5, 0.0)), 0.5, 0.0, 80)
    climbed = td["next", "pose"][:, 0].max() - td["pose"][0, 0]
    assert climbed < 0.25 * 0.5 * 8.0  # commanded 4 m
    assert int(td["next", "failure_reason"][-1]) in (Failure.OFF_MAP, Failure.STUCK)  # slid down or stalled


def test_soil_is_written_to_the_wheels():
    classes = np.full((64, 64), soil_index("mud"), np.uint8)
    _, env = drive(plane_scenario(classes=classes), 0.3, 0.0, 2)
    world = env.worlds[0]
    for j in world.wheels:
        info = world.client.getDynamicsInfo(world.body, j)
        assert info[1] == pytest.approx(0.25)  # lateral friction of mud
        assert info[6] == pytest.approx(0.22 * env.robot.wheel_radius)  # rolling friction = Crr * r


def test_uphill_costs_more_energy_than_downhill():
    sc_up = ramp(10, "grass", start=(-4.0, 0.0), goal=(6.0, 0.0))
    sc_down = ramp(10, "grass", start=(4.0, 0.0), goal=(-6.0, 0.0))
    up, _ = drive(sc_up, 0.6, 0.0, 40)
    down, _ = drive(sc_down, 0.6, 0.0, 40)
    for key in ("energy", "wheel_energy"):
        assert up["next", key].sum() > 1.5 * down["next", key].sum(), key
    assert up["next", "pose"][-1, 2] > up["pose"][0, 2] + 0.3
    assert down["next", "pose"][-1, 2] < down["pose"][0, 2] - 0.3


def test_driving_against_the_grain_costs_more():
    """Directional terrain, grain along +x: the same plane driven with and against it."""
    def run(start, goal):
        sc = plane_scenario(soil="sand", kind="directional", grain=0.0, start=start, goal=goal)
        td, env = drive(sc, 0.6, 0.0, 30)
        return td["next"], env

    with_grain, env = run((-4.0, 0.0), (6.0, 0.0))
    against, _ = run((4.0, 0.0), (-6.0, 0.0))
    factor = 1 + env.costs.config.kappa_direction
    per_metre = [td["cost"].sum() / td["stride_history"][:, 0].sum() for td in (with_grain, against)]
    assert float(per_metre[1] / per_metre[0]) == pytest.approx(factor, rel=0.02)
    for key in ("energy", "wheel_energy"):  # rolling resistance, in the model and in PyBullet, scales too
        assert against[key].sum() > 1.1 * with_grain[key].sum(), key


def test_goal_reached_terminates_with_success_and_bonus():
    td, env = drive(plane_scenario(start=(-2.0, 0.0), goal=(1.0, 0.0)), 0.8, 0.0, 100)
    last = td["next"][-1]
    assert last["terminated"] and last["success"] and not last["truncated"]
    assert int(last["failure_reason"]) == Failure.NONE
    assert float(last["reward"] - last["paper_reward"]) > env.settings.goal_bonus - 1.0


def test_time_limit_truncates():
    td, _ = drive(plane_scenario(), 0.0, 0.0, 100, max_steps=7)
    assert len(td) == 7 and td["next", "truncated"][-1] and not td["next", "terminated"][-1]


def test_stuck_when_not_moving_for_stuck_time():
    td, env = drive(plane_scenario(), 0.0, 0.0, 100)
    steps = round(env.safety.stuck_time / env.settings.control_dt)
    assert len(td) == steps
    assert int(td["next", "failure_reason"][-1]) == Failure.STUCK and td["next", "terminated"][-1]


def test_stuck_against_an_obstacle():
    rock = np.array([[-2.0, 0.0, 0.5]], np.float32)
    td, _ = drive(plane_scenario(obstacles=rock), 0.6, 0.0, 200)
    assert td["next", "pose"][:, 0].max() < -2.5 + 0.1  # stopped at the rock's face
    assert int(td["next", "failure_reason"][-1]) == Failure.STUCK


def test_leaving_the_map_fails():
    # heading -y (towards the goal); the map edge is 3.9 m away and the edge margin 1 m
    td, env = drive(plane_scenario(size=32, start=(0.0, 0.0), goal=(0.0, -9.5)), 1.0, 0.0, 100)
    assert int(td["next", "failure_reason"][-1]) == Failure.OFF_MAP and td["next", "terminated"][-1]
    assert not env.maps.inside(td["next", "pose"][-1:, :2], env.edge_margin).any()
    assert env.maps.inside(td["next", "pose"][-2:-1, :2], env.edge_margin).all()


def test_tips_past_the_pitch_limit():
    td, _ = drive(ramp(38, "asphalt", start=(-1.0, 0.0), goal=(3.0, 0.0)), 0.5, 0.0, 50)
    assert int(td["next", "failure_reason"][-1]) == Failure.TIP and td["next", "terminated"][-1]
    assert td["next", "attitude"][-1, 1].abs() > math.radians(35)


def test_rolls_past_the_roll_limit():
    sc = plane_scenario(gradient=(0.0, math.tan(math.radians(43))), start=(-2.0, 0.0), goal=(3.0, 0.0))
    td, _ = drive(sc, 0.5, 0.0, 50)
    assert int(td["next", "failure_reason"][-1]) == Failure.ROLL
    assert td["next", "attitude"][-1, 0].abs() > math.radians(40)


def test_flip_is_detected():
    env = HuskyTerrainEnv(plane_scenario(), seed=0)
    td = env.reset()
    world = env.worlds[0]
    pos, _ = world.client.getBasePositionAndOrientation(world.body)
    world.client.resetBasePositionAndOrientation(world.body, [pos[0], pos[1], 0.6],
                                                 pybullet.getQuaternionFromEuler([math.pi, 0, 0]))
    td["action"] = torch.zeros(1, 2)
    nxt = env.step(td)["next"]
    assert nxt["attitude"][0, 2] < 0  # up_z
    assert int(nxt["failure_reason"]) == Failure.FLIP and nxt["terminated"].all()


def test_asphalt_traction_limit():
    """Asphalt (mu 0.7, atan = 35 deg): 30 deg is climbed to the goal; at 34 deg the wheels slip, losing over half."""
    commanded = 1.0 * 15.0
    ok, _ = drive(ramp(30, "asphalt", start=(-5.0, 0.0), goal=(6.0, 0.0)), 1.0, 0.0, 150)
    assert ok["next", "success"][-1]
    steep, _ = drive(ramp(34, "asphalt", start=(-5.0, 0.0), goal=(6.5, 0.0)), 1.0, 0.0, 150)
    climbed = steep["next", "pose"][:, 0].max() - steep["pose"][0, 0]
    assert climbed < 0.5 * commanded
    assert not steep["next", "success"].any()
