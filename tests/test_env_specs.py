"""HuskyTerrainEnv: specs, rollouts, partial resets, determinism, bookkeeping and input validation."""

import math

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from quasinav.costs import Transition
from quasinav.envs import HuskyTerrainEnv
from quasinav.terrain import plane_scenario
from quasinav.terrain import make_scenario


def constant(v, w):
    return lambda td: td.set("action", torch.tensor([v, w]).expand(*td.shape, 2).clone())


def random_actions(seed, steps, n):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(steps, n, 2, generator=g) * torch.tensor([2.0, 4.0]) - torch.tensor([1.0, 2.0])


def play(env, actions):
    """Step ``env`` through ``actions`` (T, N, 2) from a reset; the stacked ``next`` tensordicts."""
    td, out = env.reset(), []
    for a in actions:
        td["action"] = a
        td = env.step(td)["next"]
        out.append(td.clone())
    return torch.stack(out)


@pytest.fixture(scope="module")
def small_scenario():
    return make_scenario("hill", seed=0, size=64, start_goal_offset=5.0, hill_height=1.0, hill_sigma=2.0)


@pytest.mark.parametrize("name", ["undulating", "hill", "directional"])
def test_check_env_specs_batch_of_two(name):
    env = HuskyTerrainEnv(name, num_envs=2, seed=0, max_steps=8)
    check_env_specs(env)
    assert env.batch_size == torch.Size([2])
    assert env.reward_key == "reward"
    env.close()


def test_rollout_keys_and_bookkeeping(small_scenario):
    env = HuskyTerrainEnv(small_scenario, num_envs=2, seed=0, max_steps=50)
    td = env.rollout(10, constant(0.6, 0.1))
    nxt = td["next"]
    assert td.shape == (2, 10)
    for key in ("cost", "unsafe", "energy", "wheel_energy", "paper_reward", "reward"):
        assert nxt[key].shape == (2, 10, 1) and nxt[key].dtype == torch.float32, key
    assert (nxt["cost"] >= 0).all()
    assert set(nxt["unsafe"].unique().tolist()) <= {0.0, 1.0}
    p_base = env.energy_model.config.p_base
    assert (nxt["energy"] >= p_base * env.settings.control_dt - 1e-4).all()  # the hotel load alone
    assert (nxt["wheel_energy"][:, 2:] > 0).all()  # the motors work once the robot moves
    assert (td["cost"][:, 0] == 0).all()  # zero after reset


def test_cost_is_the_scenario_cost_of_the_realised_motion(small_scenario):
    env = HuskyTerrainEnv(small_scenario, seed=0, max_steps=50)
    td = env.rollout(12, constant(0.7, 0.2))
    terrain = small_scenario.terrain
    p0, p1 = td["pose"][0, :, :2].double().numpy(), td["next", "pose"][0, :, :2].double().numpy()
    mid = (p0 + p1) / 2
    t = Transition(
        dd=np.linalg.norm(p1 - p0, axis=-1), dz=terrain.height_at(*p1.T) - terrain.height_at(*p0.T),
        crr=terrain.sample(terrain.rolling_resistance, *mid.T), v_soil=terrain.sample(terrain.nominal_speed, *mid.T),
    )
    expected = small_scenario.costs.cost("hill", t)
    np.testing.assert_allclose(td["next", "cost"][0, :, 0].numpy(), expected, rtol=1e-4, atol=1e-5)  # float32 maps


def test_pure_paper_reward_when_goal_terms_are_off(small_scenario):
    env = HuskyTerrainEnv(small_scenario, seed=0, goal_bonus=0.0, progress_weight=0.0, failure_penalty=0.0)
    td = env.rollout(5, constant(0.5, 0.0))
    torch.testing.assert_close(td["next", "reward"], td["next", "paper_reward"])
    env_goal = HuskyTerrainEnv(small_scenario, seed=0, progress_weight=2.0)
    td_goal = env_goal.rollout(5, constant(0.5, 0.0))
    progress = -(td_goal["next", "goal_vector"][..., :2].norm(dim=-1) - td_goal["goal_vector"][..., :2].norm(dim=-1))
    torch.testing.assert_close(td_goal["next", "reward"][..., 0],
                               td_goal["next", "paper_reward"][..., 0] + 2.0 * progress, rtol=1e-4, atol=1e-5)


def test_partial_reset_resets_only_masked_envs(small_scenario):
    env = HuskyTerrainEnv(small_scenario, num_envs=2, seed=0)
    start = env.reset()["pose"].clone()
    td = env.rollout(10, constant(0.8, 0.0), auto_reset=False, tensordict=env.reset())
    moved = td["next", "pose"][:, -1]
    assert ((moved[:, :2] - start[:, :2]).norm(dim=-1) > 0.5).all()
    current = td["next"][:, -1].exclude("reward", "done", "terminated", "truncated")
    current["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(current)
    torch.testing.assert_close(out["pose"][0, :2], start[0, :2], atol=2e-3, rtol=0)  # back at the start
    torch.testing.assert_close(out["pose"][1], moved[1])  # untouched


def test_rollout_truncates_and_auto_resets():
    env = HuskyTerrainEnv(plane_scenario(), num_envs=2, seed=0, max_steps=4)
    td = env.rollout(10, constant(0.5, 0.0), break_when_any_done=False)
    truncated = td["next", "truncated"][..., 0]
    assert truncated[:, [3, 7]].all() and truncated.sum() == 4
    assert not td["next", "terminated"].any()
    torch.testing.assert_close(td["pose"][:, 4], td["pose"][:, 0], atol=2e-3, rtol=0)  # restarted


def test_same_seed_same_trajectory_and_reseeding():
    kw = dict(num_envs=2, random_start_goal=True, min_start_goal_distance=4.0, start_yaw_noise=0.5)
    sc = make_scenario("undulating", seed=1, size=64)
    actions = random_actions(0, 15, 2)
    a = play(HuskyTerrainEnv(sc, seed=7, **kw), actions)
    env = HuskyTerrainEnv(sc, seed=7, **kw)
    b = play(env, actions)
    torch.testing.assert_close(a["pose"], b["pose"], rtol=0, atol=0)
    torch.testing.assert_close(a["energy"], b["energy"], rtol=0, atol=0)
    env.set_seed(7)
    c = play(env, actions)
    torch.testing.assert_close(a["pose"], c["pose"], rtol=0, atol=0)
    d = play(HuskyTerrainEnv(sc, seed=8, **kw), actions)
    assert not torch.allclose(a["pose"][0], d["pose"][0])


def test_map_swapping_per_episode():
    maps = [make_scenario("hill", seed=s, size=64, start_goal_offset=4.0) for s in range(3)]
    env = HuskyTerrainEnv(maps, num_envs=2, seed=0)
    seen = set()
    for _ in range(6):
        env.reset()
        seen |= set(env._map_ids.tolist())
        world = env.worlds[0]
        sc = maps[int(env._map_ids[0])]
        xs = np.linspace(-5, 5, 11)
        hits = world.client.rayTestBatch([[x, 1.0, 50] for x in xs], [[x, 1.0, -50] for x in xs])
        z = np.array([h[3][2] for h in hits if h[0] == world.terrain])
        x_hit = np.array([x for x, h in zip(xs, hits) if h[0] == world.terrain])
        assert len(x_hit) >= 8
        np.testing.assert_allclose(z, sc.terrain.height_at(x_hit, np.ones_like(x_hit)), atol=1e-4)
    assert seen == {0, 1, 2}


def test_clipping_and_bad_actions():
    env = HuskyTerrainEnv(plane_scenario(), seed=0)
    td = env.rollout(20, constant(50.0, 0.0))
    assert td.shape == (1, 20)
    assert td["next", "velocity"][0, :, 0].max() <= env.robot.v_max * 1.1
    assert td["next", "velocity"][0, -1, 0] > 0.8 * env.robot.v_max
    td = env.reset()
    for bad in (math.nan, math.inf):
        td["action"] = torch.tensor([[0.5, bad]])
        with pytest.raises(ValueError, match="NaN or inf"):
            env.step(td)


def test_bad_construction_arguments(small_scenario):
    with pytest.raises(ValueError, match="unknown scenario 'moon'"):
        HuskyTerrainEnv("moon")
    with pytest.raises(ValueError, match="num_envs"):
        HuskyTerrainEnv(small_scenario, num_envs=0)
    with pytest.raises(ValueError, match="wheel_torqe"):
        HuskyTerrainEnv(small_scenario, wheel_torqe=3.0)
    with pytest.raises(ValueError, match="control_dt"):
        HuskyTerrainEnv(small_scenario, control_dt=0.1001)
    with pytest.raises(ValueError, match="max_steps"):
        HuskyTerrainEnv(small_scenario, max_steps=0)


def test_map_stack_heights_match_the_terrain_map_up_to_the_borders(small_scenario):
    env = HuskyTerrainEnv(small_scenario, seed=0)
    x_min, x_max, y_min, y_max = small_scenario.terrain.extent
    g = np.random.default_rng(0)
    xs = np.concatenate([g.uniform(x_min - 1, x_max + 1, 200), [x_max, x_max, x_min]])
    ys = np.concatenate([g.uniform(y_min - 1, y_max + 1, 200), [y_max, y_min, y_max]])
    xy = torch.tensor(np.stack([xs, ys], -1), dtype=torch.float32)
    got = env.maps.height(xy, torch.zeros(len(xs), dtype=torch.long)).numpy()
    expected = small_scenario.terrain.height_at(xy[:, 0].double().numpy(), xy[:, 1].double().numpy())
    np.testing.assert_allclose(got, expected, atol=1e-4)



def test_map_stack_effective_crr_matches_the_scenario():
    sc = make_scenario("directional", seed=2, size=64)
    env = HuskyTerrainEnv(sc, seed=0)
    g = np.random.default_rng(1)
    x_min, x_max, y_min, y_max = sc.terrain.extent
    xy = np.stack([g.uniform(x_min, x_max, 300), g.uniform(y_min, y_max, 300)], -1)
    heading = g.uniform(-np.pi, np.pi, 300)
    got = env.maps.effective_crr(torch.tensor(xy, dtype=torch.float32), torch.tensor(heading, dtype=torch.float32),
                                 torch.zeros(300, dtype=torch.long))
    expected = sc.effective_crr(xy[:, 0], xy[:, 1], heading)
    assert expected.max() > sc.terrain.rolling_resistance.max()  # the grain factor is active
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-5)


def test_a_non_finite_backend_state_raises():
    env = HuskyTerrainEnv(plane_scenario(), seed=0)
    td = env.reset()
    row = env.worlds[0].step(0.0, 0.0)
    row[4] = math.nan  # pitch, as a physics blow-up would give
    env.worlds[0].step = lambda v, w: row
    td["action"] = torch.zeros(1, 2)
    with pytest.raises(ValueError, match="backend state 'pitch' is NaN or inf at env index \\[0\\]"):
        env.step(td)
