"""Baselines: the fixed planner + pursuit rows (GANav-inspired class-cost planner, oracle, shortest safe path,
straight line) and QRL: what each reads, that the non-learners never change, and that each runs end to end."""

import json

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from quasinav.agent.algorithms.qrl import quasimetric_advantage
from quasinav.agent.networks import PursuitPrior
from quasinav.config.compose import compose_config
from quasinav.planning import build_cost_graph
from quasinav.planning.class_cost import class_cost_per_metre
from quasinav.planning.route_field import RouteGuidance
from quasinav.terrain import make_scenario
from quasinav.training.loop import build, run
from reference_checks import heap_dijkstra

SMOKE = ["experiment=smoke", "logger=none"]


def test_class_cost_route_equals_a_direct_dijkstra_on_the_class_cost_map():
    sc = make_scenario("undulating", seed=7, size=24)
    stride = 2
    guide = RouteGuidance([sc], mode="class_cost", stride=stride)
    graph = build_cost_graph(sc, "energy", stride=stride)  # the safe edge structure only
    coo = graph.matrix.tocoo()
    cell_cost = class_cost_per_metre(sc.terrain.classes)  # the class-cost map, cell by cell
    ii, jj = np.unravel_index(np.arange(graph.xy.shape[0]), graph.shape)
    node_cost = cell_cost[ii * stride, jj * stride]
    edges = {(a, b): float(np.linalg.norm(graph.xy[b] - graph.xy[a]) * (node_cost[a] + node_cost[b]) / 2)
             for a, b in zip(coo.row, coo.col)}
    goal_node = int(np.argmin(np.linalg.norm(graph.xy - np.asarray(sc.goal), axis=-1)))
    goal_xy = graph.xy[goal_node]
    guide.goal_radius = 1e-6  # start the search at exactly the goal node
    guide.plan(torch.tensor([0]), torch.tensor(goal_xy[None], dtype=torch.float32))
    expected = heap_dijkstra({(b, a): w for (a, b), w in edges.items()}, graph.xy.shape[0], goal_node)  # to the goal
    reached = np.isfinite(expected)
    assert reached.sum() > 0.5 * reached.size
    lengths = np.array([np.linalg.norm(graph.xy[b] - graph.xy[a]) for a, b in zip(coo.row, coo.col)])
    scale = lengths.sum() / sum(edges.values())  # the guidance's normalisation to metres of average terrain
    np.testing.assert_allclose(guide.cost_to_go[0].numpy()[reached], expected[reached] * scale, rtol=1e-4, atol=1e-4)


def test_class_cost_prices_each_edge_by_its_soils_per_metre():
    sc = make_scenario("undulating", seed=3, size=24)
    g = RouteGuidance([sc], mode="class_cost").graphs[0]
    per_metre = g.class_cost / g.lengths
    soil = class_cost_per_metre(sc.terrain.sample(sc.terrain.classes, g.xy[:, 0], g.xy[:, 1]).astype(int))
    np.testing.assert_allclose(per_metre, (soil[g.src] + soil[g.dst]) / 2)
    assert soil.min() < soil.max()  # the map has more than one navigability level, so the prices differ
    assert set(np.unique(soil)) <= {1.0, 2.0, 4.0}


@pytest.mark.parametrize("route", ["class_cost", "oracle", "distance", "none"])
def test_pursuit_followers_act_exactly_as_pure_pursuit_and_never_learn(route):
    algo = "ganav_style" if route == "class_cost" else "pursuit"
    env, learner = build(compose_config("train", [*SMOKE, f"algo={algo}", f"algo.route={route}"]))
    assert not learner.learns and learner.quasimetric is None
    before = {k: v.clone() for k, v in learner.actor.state_dict().items()}
    batch, mask = learner.collect(env, 5)
    assert learner.update(batch, mask) == {}
    assert all(torch.equal(before[k], v) for k, v in learner.actor.state_dict().items())
    td = env.reset()
    learner.begin_episodes(env)
    td = learner.deployment_policy()(td)
    steer = td["route_vector"] if route != "none" else td["goal_vector"]
    low, high = learner.action_bounds
    prior = PursuitPrior(torch.nn.Identity(), low, high).prior(steer)
    unit = (2 * (prior - low) / (high - low) - 1).clamp(-0.95, 0.95)  # the actor's clamp of the prior
    np.testing.assert_allclose(td["action"].detach(), (low + (high - low) * (unit + 1) / 2).detach(), atol=1e-5)
    env.close()


def test_ganav_style_refuses_an_ablation_that_changes_its_planner():
    with pytest.raises(ValueError, match="algo.route must be class_cost, got 'oracle'"):
        build(compose_config("train", [*SMOKE, "algo=ganav_style", "ablation=route_oracle"]))


def test_fixed_policies_refuse_shaping_and_random_deploys_as_itself():
    with pytest.raises(ValueError, match="does not learn: algo.shaping must be false"):
        build(compose_config("train", [*SMOKE, "algo=pursuit", "algo.shaping=true"]))
    env, learner = build(compose_config("train", [*SMOKE, "algo=random"]))
    td = learner.deployment_policy()(env.reset())
    low, high = learner.action_bounds
    assert ((td["action"] >= low) & (td["action"] <= high)).all()
    env.close()


def test_pursuit_follower_refuses_a_tightener_and_a_missing_prior():
    with pytest.raises(ValueError, match="tightening.kind must be none, got 'pi'"):
        build(compose_config("train", [*SMOKE, "algo=pursuit", "tightening=pi"]))
    with pytest.raises(ValueError, match="algo.pursuit_prior must be true"):
        build(compose_config("train", [*SMOKE, "algo=pursuit", "algo.pursuit_prior=false"]))


def test_quasimetric_advantage_is_the_one_step_cost_to_go_improvement():
    td = TensorDict({"qm_distance": torch.tensor([[10.0], [3.0], [1.0]]),
                     "next": {"qm_distance": torch.tensor([[9.5], [3.5], [0.4]]),
                              "qm_cost": torch.tensor([[1.0], [0.2], [0.3]]),
                              "success": torch.tensor([[False], [False], [True]])}}, [3])
    # 10 - 1 - 9.5; 3 - 0.2 - 3.5 (moving away costs); 1 - 0.3 - 0 (the goal: no cost to go)
    np.testing.assert_allclose(quasimetric_advantage(td).squeeze(-1), [-0.5, -0.7, 0.7], atol=1e-6)


def test_qrl_trains_its_quasimetric_and_actor_without_a_critic_or_constraint():
    env, learner = build(compose_config("train", [*SMOKE, "algo=qrl"]))
    assert learner.quasimetric is not None and learner.cost_critic is None and not learner.trains_critics
    assert learner.prepare[-1].in_keys == ["observation"]  # the policy sees no quasimetric feature
    actor = {k: v.clone() for k, v in learner.actor.state_dict().items()}
    critic = {k: v.clone() for k, v in learner.critic.state_dict().items()}
    qm = {k: v.clone() for k, v in learner.quasimetric.state_dict().items()}
    batch, mask = learner.collect(env, 10)
    metrics = learner.update(batch, mask)
    assert "quasimetric/loss_push" in metrics and "critic/loss" not in metrics
    assert any(not torch.equal(actor[k], v) for k, v in learner.actor.state_dict().items())
    assert any(not torch.equal(qm[k], v) for k, v in learner.quasimetric.state_dict().items())
    assert all(torch.equal(critic[k], v) for k, v in learner.critic.state_dict().items())
    env.close()
    with pytest.raises(ValueError, match="tightening.kind must be none, got 'ucb'"):
        build(compose_config("train", [*SMOKE, "algo=qrl", "tightening=ucb"]))


@pytest.mark.parametrize("overrides", [["algo=qrl"], ["algo=ganav_style"], ["algo=pursuit"], ["algo=random"],
                                       ["algo=pursuit", "algo.route=distance"]])
def test_baseline_runs_end_to_end_and_writes_eval_json(tmp_path, overrides):
    out = run(compose_config("train", [*SMOKE, *overrides]), tmp_path)
    record = json.loads((tmp_path / "eval.json").read_text())
    assert out["status"] == "completed" and record["algo"] == overrides[0].split("=")[1]
    assert record["episodes"] == 2 and (out["frames"] == 0) == (overrides[0] != "algo=qrl")


def test_random_policy_acts_uniformly_within_the_bounds_whatever_it_sees():
    env, learner = build(compose_config("train", [*SMOKE, "algo=random"]))
    td = env.reset()
    low, high = learner.action_bounds
    torch.manual_seed(0)
    actions = torch.stack([learner.policy(td.clone())["action"] for _ in range(400)]).reshape(-1, 2)
    assert not learner.learns and ((actions >= low) & (actions <= high)).all()
    # uniform: each coordinate's mean at the middle of its range, within 5 standard errors
    centre, se = (low + high) / 2, (high - low) / (12 ** 0.5 * actions.shape[0] ** 0.5)
    assert ((actions.mean(0) - centre).abs() < 5 * se).all()
    env.close()
