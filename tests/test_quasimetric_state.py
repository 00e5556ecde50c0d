"""The quasimetric's state: terrain read from the map, the same function for the env, the route graph and the
held-out check; the local frame; the model and config that select it."""

import dataclasses
import math

import numpy as np
import pytest
import torch
from hydra.errors import ConfigCompositionException
from tensordict import TensorDict

from quasinav.agent import collect_episodes, make_env
from quasinav.agent.networks import QuasimetricFeatures, QuasimetricModel
from quasinav.config.compose import compose_config
from quasinav.planning.route_field import RouteGuidance
from quasinav.training.loop import build
from quasinav.terrain import TerrainMap, make_scenario, soil_index
from quasinav.transforms.quasimetric_state import (LOCAL_SCALE, QM_SCALE, TERRAIN_CHANNELS, QuasimetricState,
                                                   local_frame, qm_state_size)

CHANNEL = {name: 3 + k for k, name in enumerate(TERRAIN_CHANNELS)}


@pytest.fixture(scope="module")
def directional():
    return make_scenario("directional", seed=0, size=64, start_goal_offset=4.0)


def _with_soil(scenario, soil: str):
    t = scenario.terrain
    classes = np.full(t.shape, soil_index(soil), dtype=np.uint8)
    return dataclasses.replace(scenario, terrain=TerrainMap(t.heights, classes, t.resolution, t.origin, t.obstacles))


def test_shapes_and_sizes(directional):
    state = QuasimetricState([directional, directional], "terrain")
    points = torch.zeros(5, 7, 3)
    assert state(points, torch.zeros(5, 7, dtype=torch.long)).shape == (5, 7, qm_state_size("terrain"))
    assert qm_state_size("terrain") == 3 + len(TERRAIN_CHANNELS) == state.size
    assert QuasimetricState([], "position")(points).shape == (5, 7, 3)


def test_terrain_channels_are_the_map_fields_at_the_nearest_sample(directional):
    t = directional.terrain
    i, j = 17, 40
    x, y = t.xy_of(i, j)
    z = float(t.heights[i, j])
    row = QuasimetricState([directional], "terrain", scale=2.0)(
        torch.tensor([[x + 0.1, y - 0.1, z]], dtype=torch.float64), torch.tensor([0]))[0].numpy()
    np.testing.assert_allclose(row[:3], np.array([x + 0.1, y - 0.1, z]) / 2.0, rtol=1e-6)
    assert row[CHANNEL["crr"]] == pytest.approx(t.rolling_resistance[i, j] / 0.07, rel=1e-6)  # Crr of grass = 1
    assert row[CHANNEL["mu"]] == pytest.approx(t.friction[i, j])
    assert row[CHANNEL["slope"]] == pytest.approx(t.slope[i, j])
    np.testing.assert_allclose(row[[CHANNEL["gradient_x"], CHANNEL["gradient_y"]]], t.gradient[i, j], rtol=1e-6)
    np.testing.assert_allclose(row[[CHANNEL["normal_x"], CHANNEL["normal_y"], CHANNEL["normal_z"]]], t.normal[i, j],
                               rtol=1e-6)
    grain = directional.grain[i, j]
    np.testing.assert_allclose(row[[CHANNEL["grain_cos"], CHANNEL["grain_sin"]]], [math.cos(grain), math.sin(grain)],
                               atol=1e-6)


def test_two_maps_differing_only_in_soil_give_different_states(directional):
    grass, mud = _with_soil(directional, "grass"), _with_soil(directional, "mud")
    state = QuasimetricState([grass, mud], "terrain")
    point = torch.tensor([[1.0, -2.0, 0.3]]).expand(2, 3)
    rows = state(point, torch.tensor([0, 1]))
    differs = (rows[0] != rows[1]).numpy()
    assert differs[CHANNEL["crr"]] and differs[CHANNEL["mu"]]  # grass vs mud
    assert rows[1, CHANNEL["crr"]] > rows[0, CHANNEL["crr"]]  # mud rolls harder
    assert not differs[[k for name, k in CHANNEL.items() if name not in ("crr", "mu")] + [0, 1, 2]].any()
    position_only = QuasimetricState([grass, mud], "position")(point, torch.tensor([0, 1]))
    assert torch.equal(position_only[0], position_only[1])  # blind to the soil


def test_grain_features_are_zero_without_grain():
    hill = make_scenario("hill", seed=0, size=48, start_goal_offset=3.0)
    assert hill.grain is None
    t = hill.terrain
    xy = np.stack(t.xy_of(np.arange(0, 48, 5), np.arange(0, 48, 5)), -1)
    rows = QuasimetricState([hill], "terrain")(torch.tensor(np.column_stack([xy, np.zeros(len(xy))])),
                                               torch.zeros(len(xy), dtype=torch.long))
    assert (rows[:, [CHANNEL["grain_cos"], CHANNEL["grain_sin"]]] == 0).all()
    assert (rows[:, CHANNEL["normal_z"]] > 0.5).all()  # the other channels are filled


def test_route_graph_node_states_are_the_state_function_of_the_nodes(directional):
    for inputs in ("position", "terrain"):
        guide = RouteGuidance([directional], "learned", QuasimetricModel("iqe", 16, 4, 32, inputs))
        g = guide.graphs[0]
        z = directional.terrain.height_at(g.xy[:, 0], g.xy[:, 1])
        expected = QuasimetricState([directional], inputs)(torch.tensor(np.column_stack([g.xy, z])),
                                                           torch.zeros(g.n, dtype=torch.long))
        assert g.states.shape == (g.n, qm_state_size(inputs))
        torch.testing.assert_close(g.states, expected, rtol=0, atol=0)


def test_env_writes_each_envs_own_map_at_pose_and_goal(directional):
    mud = _with_soil(directional, "mud")
    maps = [directional, mud]
    env = make_env("twin", maps, 6, 0, max_steps=5, qm_inputs="terrain", random_start_goal=True,
                   min_start_goal_distance=3.0)
    assert env.observation_spec["qm_state"].shape == (6, qm_state_size("terrain"))
    td = env.rollout(3)
    state = QuasimetricState(maps, "terrain")
    ids, goals = env.base_env.map_ids, env.base_env.goals
    last = td[:, -1]["next"]
    torch.testing.assert_close(last["qm_state"], state(last["pose"][:, :3], ids))
    goal_z = last["pose"][:, 2] + last["goal_vector"][:, 2]
    torch.testing.assert_close(last["qm_goal"], state(torch.cat([goals, goal_z[:, None]], -1), ids), atol=1e-5,
                               rtol=0)
    on_mud = ids == 1
    assert on_mud.any() and (~on_mud).any()
    assert (last["qm_state"][on_mud, CHANNEL["crr"]] == 0.22 / 0.07).all()


def test_position_inputs_are_unchanged_by_the_state_function():
    env = make_env("twin", make_scenario("hill", seed=0, size=48, start_goal_offset=3.0), 2, 0, max_steps=5)
    td = env.reset()
    torch.testing.assert_close(td["qm_state"], td["pose"][:, :3] / QM_SCALE, rtol=0, atol=0)


def test_terrain_inputs_need_maps_and_map_ids(directional):
    with pytest.raises(ValueError, match="scenarios"):
        QuasimetricState([], "terrain")
    with pytest.raises(ValueError, match="map_ids"):
        QuasimetricState([directional], "terrain")(torch.zeros(1, 3))
    with pytest.raises(ValueError, match="'soil'"):
        QuasimetricState([directional], "soil")


def test_local_frame_distances_ignore_where_the_pair_is():
    torch.manual_seed(0)
    states = torch.randn(10, 3)
    shift = torch.tensor([5.0, -3.0, 0.5]) / QM_SCALE  # the same pair 5 m east, 3 m south and 0.5 m up
    local, world = (QuasimetricModel("iqe", 16, 4, 32, frame=f) for f in ("local", "world"))
    goals = states + torch.randn(10, 3) * 0.1
    with torch.no_grad():
        torch.testing.assert_close(local.distance(states + shift, goals + shift), local.distance(states, goals))
        assert not torch.allclose(world.distance(states + shift, goals + shift), world.distance(states, goals))
        framed = local_frame(goals, states)
        torch.testing.assert_close(framed, (goals - states) * QM_SCALE / LOCAL_SCALE)
    with pytest.raises(ValueError, match="frame"):
        QuasimetricModel("iqe", 16, 4, 32, frame="body")


def test_features_and_route_weights_use_the_models_frame(directional):
    torch.manual_seed(0)
    model = QuasimetricModel("iqe", 16, 4, 32, "terrain", frame="local")
    guide = RouteGuidance([directional], "learned", model)
    g = guide.graphs[0]
    raw = model.distance(g.states[g.src], g.states[g.dst]).detach().double().numpy()
    np.testing.assert_allclose(guide.edge_weights(0), raw * g.lengths.sum() / raw.sum(), rtol=1e-5)
    td = TensorDict({"qm_state": g.states[:4], "qm_goal": g.states[4:8]}, [4])
    out = QuasimetricFeatures(model)(td)
    torch.testing.assert_close(out["qm_distance"][:, 0], model.distance(g.states[:4], g.states[4:8]).detach())


def test_config_selects_the_inputs_and_training_runs_on_them():
    assert compose_config("train").quasimetric.inputs.name == "terrain"  # QuasiNav's (conf/algo/quasinav.yaml)
    assert compose_config("train", ["algo=cpo"]).quasimetric.inputs.name == "position"  # the schema's default
    with pytest.raises(ConfigCompositionException, match="quasimetric.inputs"):
        compose_config("train", ["quasimetric.inputs=soil"])
    env, learner = build(compose_config("train", ["experiment=smoke", "logger=none", "quasimetric.inputs=terrain",
                                                  "quasimetric.frame=world", "quasimetric.loss=cost"]))
    size = qm_state_size("terrain")
    assert learner.quasimetric.embedding.state_encoder[0].in_features == size
    assert env.observation_spec["qm_goal"].shape[-1] == size and learner.guidance.graphs[0].states.shape[-1] == size
    batch, mask = collect_episodes(env, learner.policy, 20, on_reset=learner.begin_episodes)
    metrics = learner.update(batch, mask)
    env.close()
    assert np.isfinite(metrics["quasimetric/loss_push"])
