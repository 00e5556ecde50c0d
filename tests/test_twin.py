"""TwinTerrainEnv: specs, determinism, batching, per-env maps gathered from the stack, and its physics rules."""

import math

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from quasinav.costs import EnergyModel, Failure
from quasinav.terrain.analytic import plane_scenario
from quasinav.validation.twin_calibration import climb_progress, stays_upright
from quasinav.envs.kinematics import TwinConstants, contact_attitude
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.terrain import SOILS, make_scenario, soil_index
from quasinav.transforms import TerrainFeatures


def small(name="hill", seed=0):
    return make_scenario(name, seed, size=48, start_goal_offset=3.0, n_rocks=3)


def rollout(env, actions):
    """Step through ``actions (T, N, 2)`` without resets; the stacked ``next`` TensorDicts."""
    td = env.reset()
    out = []
    for a in actions:
        td = env.step(td.set("action", a))["next"]
        out.append(td.clone())
    return torch.stack(out)


def random_actions(env, steps, seed):
    g = torch.Generator().manual_seed(seed)
    lo, hi = env.action_spec.space.low, env.action_spec.space.high
    return lo + (hi - lo) * torch.rand((steps, *lo.shape), generator=g)


@pytest.mark.parametrize("name", ["undulating", "hill", "directional"])
def test_specs(name):
    check_env_specs(TwinTerrainEnv(small(name), num_envs=3, max_steps=4))


def test_specs_with_the_feature_transform():
    env = TwinTerrainEnv(small("undulating"), num_envs=2, max_steps=4)
    env = TransformedEnv(env, TerrainFeatures.for_env(env))
    check_env_specs(env)
    assert env.rollout(2)["next", "terrain_features"].shape == (2, 2, 18)


def test_same_seed_same_rollout_and_other_seed_differs():
    def make(seed):
        return TwinTerrainEnv([small("hill", s) for s in range(3)], num_envs=4, seed=seed, random_start_goal=True,
                              min_start_goal_distance=4.0, start_yaw_noise=0.5)

    a, b, c = make(1), make(1), make(2)
    actions = random_actions(a, 12, seed=0)
    ra, rb, rc = rollout(a, actions), rollout(b, actions), rollout(c, actions)
    for key in ("pose", "velocity", "attitude", "elevation_patch", "energy", "cost", "reward"):
        assert torch.equal(ra[key], rb[key]), key
    assert not torch.equal(ra["pose"], rc["pose"])


def test_batch_equals_single_envs():
    sc = small("undulating")
    batch = TwinTerrainEnv(sc, num_envs=3)
    actions = random_actions(batch, 15, seed=3)
    together = rollout(batch, actions)
    for i in range(3):
        alone = rollout(TwinTerrainEnv(sc, num_envs=1), actions[:, i:i + 1])
        for key in ("pose", "velocity", "attitude", "energy", "unsafe", "elevation_patch"):
            torch.testing.assert_close(together[key][:, i:i + 1], alone[key], msg=key)
    assert not torch.allclose(together["pose"][-1, 0], together["pose"][-1, 1])


def test_each_env_rests_on_its_own_map():
    scenarios = [small("hill", s) for s in range(3)]
    env = TwinTerrainEnv(scenarios, num_envs=12, seed=0, random_start_goal=True, min_start_goal_distance=4.0)
    out = rollout(env, random_actions(env, 5, seed=1))[-1]
    map_ids = env.map_ids.tolist()
    assert len(set(map_ids)) > 1
    a, b = env.robot.wheelbase / 2, env.robot.track / 2
    for i, k in enumerate(map_ids):
        x, y, z, yaw = out["pose"][i].double().tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        wheels = [(x + c * f - s * lft, y + s * f + c * lft) for f, lft in ((a, b), (a, -b), (-a, b), (-a, -b))]
        own = np.mean([scenarios[k].terrain.height_at(*w) for w in wheels])
        other = np.mean([scenarios[(k + 1) % 3].terrain.height_at(*w) for w in wheels])
        assert z == pytest.approx(own, abs=1e-4)
        assert abs(own - other) > 1e-3


def test_partial_reset_returns_to_start():
    env = TwinTerrainEnv(small("directional"), num_envs=2, max_steps=3)
    action = torch.tensor([[0.8, 0.3], [0.5, -0.3]])
    td = env.rollout(5, TensorDictModule(lambda pose: action, in_keys=["pose"], out_keys=["action"]),
                     break_when_any_done=False)
    assert td["next", "truncated"][:, 2].all() and not td["next", "done"][:, :2].any()
    start = torch.tensor(env.maps.scenarios[0].start)
    torch.testing.assert_close(td["pose"][:, 3, :2], start.expand(2, 2))  # the observation after the reset
    assert (td["pose"][:, 2, :2] - start).norm(dim=-1).min() > 0.03  # had moved before the truncation


def test_contact_attitude_matches_the_plane_frame():
    """pitch = asin(forward_z), roll = asin(left_z) of the body frame of a plane (computed independently)."""
    rng = np.random.default_rng(0)
    for gx, gy, yaw in rng.uniform([-0.6, -0.6, -math.pi], [0.6, 0.6, math.pi], size=(20, 3)):
        up = np.array([-gx, -gy, 1.0]) / math.sqrt(gx**2 + gy**2 + 1)
        fwd = np.array([math.cos(yaw), math.sin(yaw), gx * math.cos(yaw) + gy * math.sin(yaw)])
        fwd /= np.linalg.norm(fwd)
        left = np.cross(up, fwd)
        offsets = [(0.256, 0.2855), (0.256, -0.2855), (-0.256, 0.2855), (-0.256, -0.2855)]
        wheel_z = [gx * (math.cos(yaw) * f - math.sin(yaw) * b) + gy * (math.sin(yaw) * f + math.cos(yaw) * b)
                   for f, b in offsets]
        _, pitch, roll, up_z = contact_attitude(torch.tensor([wheel_z], dtype=torch.float64), 0.512, 0.571)
        assert float(pitch) == pytest.approx(math.asin(fwd[2]), abs=1e-9)
        assert float(roll) == pytest.approx(math.asin(left[2]), abs=1e-9)
        assert float(up_z) == pytest.approx(up[2], abs=1e-9)


def test_traction_limit_follows_friction():
    """Uphill at 0.5 m/s: gains over half the distance 3 deg below atan(traction_scale * mu), slides back
    3 deg above it."""
    c = TwinConstants()
    make = lambda sc: TwinTerrainEnv(sc, max_steps=1000)  # noqa: E731
    for mu in (0.25, 0.55):
        limit = math.degrees(math.atan(c.traction_scale * mu))
        assert climb_progress(make, limit - 3, mu, steps=20) > 0.5
        assert climb_progress(make, limit + 3, mu, steps=20) < 0


def test_tips_over_past_the_tip_angle():
    c = TwinConstants()
    make = lambda sc: TwinTerrainEnv(sc, max_steps=1000)  # noqa: E731
    assert stays_upright(make, c.tip_roll_deg - 1, math.pi / 2, mu=3.0, steps=3)
    assert not stays_upright(make, c.tip_roll_deg + 1, math.pi / 2, mu=3.0, steps=3)
    env = TwinTerrainEnv(plane_scenario(gradient=(math.tan(math.radians(c.tip_pitch_up_deg + 1)), 0.0),
                                        start=(0.0, 0.0), goal=(1.0, 0.0)), max_steps=1000)
    env.maps.fields["friction"].fill_(3.0)
    td = env.step(env.reset().set("action", torch.zeros(1, 2)))["next"]
    assert td["failure_reason"].item() == Failure.FLIP and td["done"].item()


@pytest.mark.parametrize("slope_deg", [0.0, 15.0])
def test_steady_climb_costs_the_energy_models_integral_over_the_driven_segment(slope_deg):
    """Constant speed up a constant asphalt slope: EnergyModel.segment_energy integrates the power exactly."""
    sc = plane_scenario(gradient=(math.tan(math.radians(slope_deg)), 0.0), start=(-5.0, 0.0), goal=(6.5, 0.0))
    env = TwinTerrainEnv(sc, max_steps=1000)
    out = rollout(env, torch.tensor([[[0.8, 0.0]]]).expand(60, 1, 2))[20:, 0]
    steady = out[1:]  # the 39 steps from out[0]'s pose to out[-1]'s, after 2 s of speed-up
    horizontal = float((out["pose"][-1, :2] - out["pose"][0, :2]).norm())
    rise = float(out["pose"][-1, 2] - out["pose"][0, 2])
    speed = math.hypot(horizontal, rise) / (len(steady) * env.settings.control_dt)  # along the slope
    assert speed == pytest.approx(0.8, abs=1e-3)
    expected = EnergyModel().segment_energy(horizontal, rise, SOILS[soil_index("asphalt")].crr, speed=speed)
    assert float(steady["energy"].sum()) == pytest.approx(expected, rel=1e-4)


def test_rock_stops_the_robot_before_it_overlaps():
    rock = np.array([[2.0, 0.0, 0.5]], np.float32)
    env = TwinTerrainEnv(plane_scenario(start=(-2.0, 0.0), goal=(5.0, 0.0), obstacles=rock), max_steps=1000)
    out = rollout(env, torch.tensor([[[1.0, 0.0]]]).expand(100, 1, 2))
    front = out["pose"][:, 0, 0] + env.constants.half_length
    assert front.max() <= 2.0 - 0.5 + 1e-4 and front.max() > 2.0 - 0.5 - 0.15
    assert out["velocity"][-1, 0, 0].item() == 0.0 and out["failure_reason"][-1].item() == Failure.STUCK


def test_soil_friction_is_read_per_env():
    grid = np.full((64, 64), soil_index("mud"), np.uint8)
    grid[:, 32:] = soil_index("asphalt")  # y > 0: asphalt, y < 0: mud
    slope = math.degrees(math.atan(TwinConstants().traction_scale * SOILS[soil_index("mud")].mu)) + 3
    sc = plane_scenario(gradient=(math.tan(math.radians(slope)), 0.0), classes=grid, start=(-4.0, 3.0),
                        goal=(5.0, 3.0))
    env = TwinTerrainEnv([sc, plane_scenario(gradient=sc.terrain.gradient[0, 0].tolist(), classes=grid,
                                             start=(-4.0, -3.0), goal=(5.0, -3.0))], num_envs=8, seed=0)
    out = rollout(env, torch.tensor([0.5, 0.0]).expand(20, 8, 2))
    gained = out["pose"][-1, :, 0] - out["pose"][0, :, 0]
    on_mud = env.map_ids == 1
    assert on_mud.any() and (~on_mud).any()
    assert (gained[~on_mud] > 0.5).all() and (gained[on_mud] < 0).all()


def test_constants_are_validated():
    with pytest.raises(ValueError, match="tau_v"):
        TwinConstants(tau_v=-1.0)
    with pytest.raises(ValueError, match="tip_roll_deg"):
        TwinConstants(tip_roll_deg=95.0)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_runs_on_cuda():
    env = TwinTerrainEnv(small("hill"), num_envs=5, device="cuda")
    check_env_specs(env)
    assert env.rollout(3)["next", "pose"].device.type == "cuda"
