"""OraclePursuitPolicy: steers towards its path and brings every env of a multi-map batch to its goal."""

import torch
from tensordict import TensorDict

from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.validation.sim_to_sim import scripted_episode_metrics
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.terrain import make_scenario


def test_turns_towards_the_path_and_stops_for_a_target_behind():
    path = torch.tensor([[0.0, 0.0], [4.0, 0.0]])
    policy = OraclePursuitPolicy([path, path, path], lookahead=1.0, speed=0.8)
    pose = torch.tensor([[0.0, -1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 3.0]])
    td = TensorDict(pose=pose, goal_vector=torch.zeros(3, 3), batch_size=[3])
    (v0, w0), (v1, w1), (v2, w2) = policy(td)["action"].tolist()
    assert w0 > 0 > w1 and v0 > 0.5 and v1 > 0.5  # left of the path turns right and vice versa
    assert v2 == 0.0 and abs(w2) > 1.0  # facing away: turn in place


def test_reaches_every_goal_on_several_maps():
    scenarios = [make_scenario("undulating", seed, size=48, n_rocks=2) for seed in range(3)]
    env = TwinTerrainEnv(scenarios, num_envs=6, seed=0, random_start_goal=True, min_start_goal_distance=5.0,
                         start_yaw_noise=1.0)
    td = env.reset()
    assert len(set(env.map_ids.tolist())) > 1
    metrics = scripted_episode_metrics(env, OraclePursuitPolicy.plan(env, td), td)
    assert metrics["success"].all(), metrics
