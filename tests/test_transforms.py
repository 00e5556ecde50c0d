"""Terrain-feature transforms: analytic terrain, env after reset and step, replay-buffer samples."""

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from quasinav.envs import EgocentricPatch, HuskyTerrainEnv, MapStack
from quasinav.terrain import plane_scenario
from quasinav.terrain import SOILS, soil_index, soil_table
from quasinav.transforms import (
    Elevation,
    ElevationPatch,
    Friction,
    GoalDirection,
    Gradient,
    ObstacleDensity,
    PathCurvature,
    Roughness,
    SurfaceNormal,
    TerrainClass,
    TerrainFeatures,
)

SPACING = 0.25


def sense(scenario, xy, yaw, size=16):
    """The env's raw egocentric patches of ``scenario`` at exact poses (no physics)."""
    stack = MapStack([scenario])
    xy = torch.tensor(xy, dtype=torch.float32).reshape(-1, 2)
    yaw = torch.tensor(yaw, dtype=torch.float32).reshape(-1)
    patches = EgocentricPatch(size, SPACING).sample(stack, xy, yaw, torch.zeros(len(xy), dtype=torch.long))
    return TensorDict(patches, batch_size=[len(xy)])


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.4])
def test_plane_gives_exact_gradient_normal_and_zero_roughness(yaw):
    g = np.array([0.12, -0.2])
    td = sense(plane_scenario(gradient=tuple(g)), [[0.3, -0.4], [-1.1, 2.0]], [yaw, yaw + 0.3])
    for t in (Gradient(SPACING), SurfaceNormal(SPACING), Roughness(SPACING)):
        td = t(td)
    for row, psi in enumerate([yaw, yaw + 0.3]):
        fwd, left = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
        expected = np.array([g @ fwd, g @ left])
        np.testing.assert_allclose(td["gradient"][row].numpy(), expected, atol=2e-5)
        n = np.array([-expected[0], -expected[1], 1.0]) / np.linalg.norm([-expected[0], -expected[1], 1.0])
        np.testing.assert_allclose(td["normal"][row].numpy(), n, atol=2e-5)
    assert td["roughness"].abs().max() < 1e-4


def test_roughness_is_positive_on_a_bumpy_patch():
    sc = plane_scenario()
    bumps = 0.05 * np.sin(np.arange(64) * 1.7)[:, None] * np.cos(np.arange(64) * 2.3)[None, :]
    object.__setattr__(sc.terrain, "heights", (sc.terrain.heights + bumps).astype(np.float32))
    td = Roughness(SPACING)(sense(sc, [[0.0, 0.0]], [0.0]))
    assert 0.005 < float(td["roughness"]) < 0.05


def test_class_patches_give_exact_one_hot_and_friction():
    classes = np.full((64, 64), soil_index("sand"), np.uint8)
    classes[32:] = soil_index("asphalt")  # x > 0 is asphalt
    sc = plane_scenario(classes=classes)
    td = sense(sc, [[-3.0, 0.0], [3.0, 1.0], [0.0, 0.0]], [0.3, 2.0, 0.0])
    td = Friction()(TerrainClass()(td))
    eye = torch.eye(len(SOILS))
    torch.testing.assert_close(td["terrain_class"][0], eye[soil_index("sand")])
    torch.testing.assert_close(td["terrain_class"][1], eye[soil_index("asphalt")])
    torch.testing.assert_close(td["terrain_class"][2], (eye[soil_index("sand")] + eye[soil_index("asphalt")]) / 2)
    mu = soil_table("mu")
    np.testing.assert_allclose(td["friction"][:, 0].numpy(),
                               [mu[soil_index("sand")], mu[soil_index("asphalt")],
                                (mu[soil_index("sand")] + mu[soil_index("asphalt")]) / 2], rtol=1e-6)


def test_obstacle_density_counts_the_patch_samples_inside_obstacles():
    rock = np.array([[1.0, 0.0, 0.6]], np.float32)
    sc = plane_scenario(obstacles=rock)
    td = ObstacleDensity()(sense(sc, [[0.0, 0.0], [-3.0, -3.0]], [0.0, 0.0]))
    # with yaw 0 and patch spacing = map spacing, patch samples sit on grid points of the map
    u = (np.arange(16) - 7.5) * SPACING
    px, py = np.meshgrid(u, u, indexing="ij")
    inside = ((px - 1.0) ** 2 + (py - 0.0) ** 2 <= 0.6**2).mean()
    assert inside > 0
    assert float(td["obstacle_density"][0]) == pytest.approx(inside)
    assert float(td["obstacle_density"][1]) == 0.0


def test_curvature_of_a_circle_and_of_a_straight_line():
    radius, stride = 2.0, 0.1
    headings = 1.0 - torch.arange(5) * stride / radius  # newest first, turning left
    td = TensorDict(heading_history=torch.stack([headings, torch.full((5,), 3.1)]),
                    stride_history=torch.full((2, 4), stride), batch_size=[2])
    td = PathCurvature()(td)
    torch.testing.assert_close(td["curvature"][:, 0], torch.tensor([1 / radius, 0.0]))
    wrapped = TensorDict(heading_history=torch.tensor([[-3.1, 3.1]]), stride_history=torch.tensor([[0.5]]),
                         batch_size=[1])
    assert float(PathCurvature()(wrapped)["curvature"]) == pytest.approx((2 * math.pi - 6.2) / 0.5, rel=1e-4)


def test_goal_direction_and_elevation():
    td = TensorDict(goal_vector=torch.tensor([[3.0, -4.0, 1.0]]), pose=torch.tensor([[1.0, 2.0, 0.7, 0.0]]),
                    batch_size=[1])
    td = Elevation()(GoalDirection()(td))
    torch.testing.assert_close(td["goal_direction"], torch.tensor([[0.6, -0.8, 5.0]]))
    torch.testing.assert_close(td["elevation"], torch.tensor([[0.7]]))


def test_window_must_fit_the_patch():
    td = sense(plane_scenario(), [[0.0, 0.0]], [0.0])
    with pytest.raises(ValueError, match="window=5"):
        Gradient(SPACING, window=5)(td)
    with pytest.raises(ValueError, match="patch_resolution"):
        Gradient(0.0)


@pytest.fixture(scope="module")
def feature_env():
    base = HuskyTerrainEnv(plane_scenario(gradient=(0.1, 0.05), soil="grass"), num_envs=2, seed=0, max_steps=6)
    return TransformedEnv(base, TerrainFeatures.for_env(base, include_patch=True))


def test_features_on_env_after_reset_and_step(feature_env):
    check_env_specs(feature_env)
    td = feature_env.reset()
    assert td["terrain_features"].shape == (2, 18)
    assert td["elevation_map"].shape == (2, 1, 16, 16)
    torch.testing.assert_close(td["terrain_class"], torch.eye(len(SOILS))[[soil_index("grass")] * 2])
    # the feature vector is the parts in the paper's order
    parts = ["elevation", "gradient", "normal", "terrain_class", "roughness", "friction", "obstacle_density",
             "curvature", "goal_direction"]
    torch.testing.assert_close(td["terrain_features"], torch.cat([td[k] for k in parts], -1))
    roll = feature_env.rollout(5, break_when_any_done=False)
    assert roll["next", "terrain_features"].shape == (2, 5, 18)
    assert torch.isfinite(roll["next", "terrain_features"]).all()


def test_replay_buffer_sample_features_equal_live_env(feature_env):
    roll = feature_env.rollout(6, break_when_any_done=False).reshape(-1)
    features = TerrainFeatures.for_env(feature_env.base_env, include_patch=True)
    derived = ("elevation", "gradient", "normal", "terrain_class", "roughness", "friction", "obstacle_density",
               "curvature", "goal_direction", "terrain_features", "elevation_map")
    rb = ReplayBuffer(storage=LazyTensorStorage(100), batch_size=8)
    rb.extend(roll)
    sample = rb.sample()
    raw = sample.exclude(*derived, *[("next", k) for k in derived])
    features(raw)
    features(raw["next"])
    for key in derived:
        torch.testing.assert_close(raw[key], sample[key])
        torch.testing.assert_close(raw["next", key], sample["next", key])
    # also as the buffer's own transform, on the stored raw data
    rb_t = ReplayBuffer(storage=LazyTensorStorage(100), batch_size=4, transform=TerrainFeatures.for_env(
        feature_env.base_env))
    rb_t.extend(roll.exclude(*derived))
    assert rb_t.sample()["terrain_features"].shape == (4, 18)


def test_elevation_patch_is_a_one_channel_image():
    td = sense(plane_scenario(gradient=(0.2, 0.0)), [[0.0, 0.0]], [0.0])
    out = ElevationPatch()(td)
    torch.testing.assert_close(out["elevation_map"][:, 0], td["elevation_patch"])
