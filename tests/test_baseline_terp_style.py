"""The TERP-style baseline: attention encoder, TERP's reward by hand, DDPG update, checkpoints, config, smoke run."""

import io
import json
import math
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from quasinav.agent.algorithms import ALGORITHMS
from quasinav.agent.algorithms.terp_style import TERPStyleUpdate, heading_gradients, terp_reward, terp_vector
from quasinav.agent.attention import AttentionEncoder
from quasinav.agent.learner import Learner
from quasinav.agent.modules import DeterministicAction
from quasinav.config.compose import compose_config
from quasinav.costs import Failure
from quasinav.training.loop import run
from reference_checks import assert_same

LOW, HIGH = torch.tensor([-1.0, -2.0]), torch.tensor([1.0, 2.0])
OBS_DIM = 5


def _learner(*overrides, seed=0):
    cfg = compose_config("train", ["algo=terp_style", "algo.replay_size=1000", *overrides])
    torch.manual_seed(seed)
    return Learner(cfg.algo, cfg.tightening, cfg.quasimetric, OBS_DIM, LOW, HIGH)


def _transitions(n=32, p=16, seed=1):
    g = torch.Generator().manual_seed(seed)

    def state():
        return {"policy_input": torch.randn(n, OBS_DIM, generator=g), "goal_vector": torch.randn(n, 3, generator=g),
                "elevation_patch": 0.1 * torch.randn(n, p, p, generator=g)}

    done = torch.rand(n, 1, generator=g) < 0.1
    return TensorDict({**state(), "action": torch.rand(n, 2, generator=g) * (HIGH - LOW) + LOW,
                       "next": {**state(), "shaped_reward": torch.randn(n, 1, generator=g), "done": done,
                                "terminated": done.clone()}}, [n])


def _params(module):
    return [p.detach().clone() for p in module.parameters()]


# ---------------------------------------------------------------- attention encoder
def test_attention_encoder_shapes_weights_and_gradients():
    torch.manual_seed(0)
    encoder = AttentionEncoder(grid=8)
    patch = torch.randn(3, 2, 16, 16, requires_grad=True)
    features = encoder(patch)
    assert features.shape == (3, 2, encoder.out_dim) and encoder.out_dim == 4 * 8 * 8
    assert encoder(torch.randn(5, 12, 12)).shape == (5, encoder.out_dim)  # any patch size, same features
    _, channel, spatial = encoder.attend(patch.detach().reshape(6, 16, 16))
    assert channel.shape == (6, 8) and spatial.shape == (6, 1, 8, 8)
    for weights in (channel, spatial):
        assert bool(((weights > 0) & (weights < 1)).all())
    features.square().sum().backward()
    assert patch.grad.abs().sum() > 0
    for name, param in encoder.named_parameters():
        assert param.grad is not None and param.grad.abs().sum() > 0, name


# ---------------------------------------------------------------- TERP's inputs and reward, by hand
def _profile_patch(profile):
    """A 6 x 6 patch with heights ``profile[a]`` along the heading plus a lateral tilt the heading line cancels."""
    lateral = 0.1 * (torch.arange(6.0) - 2.5)
    return torch.tensor(profile)[:, None] + lateral[None, :]


def test_heading_gradients_are_the_slopes_ahead_on_the_heading_line():
    patch = _profile_patch([9.0, 9.0, 9.0, 0.0, 0.1, -0.1])  # rows 3, 4, 5 lie ahead of a 6 x 6 patch's centre
    assert torch.allclose(heading_gradients(patch, spacing=0.5), torch.tensor([0.2, -0.4]), atol=1e-6)
    odd = torch.arange(5.0)[:, None].expand(5, 5) * 0.25  # a plane rising 0.25 m per sample forward
    assert torch.allclose(heading_gradients(odd, spacing=0.5), torch.full((2,), 0.5))
    vector = terp_vector(torch.tensor([[0.0, 2.0, 0.0]]), odd[None], spacing=0.5)
    assert torch.allclose(vector, torch.tensor([[2.0, math.pi / 2, 0.5, 0.5, 0.5, 0.5]]))


def _reward_batch():
    flat = torch.zeros(6, 6)
    return TensorDict({
        "goal_vector": torch.tensor([[3.0, 4.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]]),
        "next": {
            "goal_vector": torch.tensor([[0.0, 4.9, 0.0], [1.2, 0.0, 0.0], [0.3, 0.0, 0.0]]),
            "attitude": torch.tensor([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.0, 1.0]]),  # roll, pitch, up_z
            "elevation_patch": torch.stack([_profile_patch([9.0, 9.0, 9.0, 0.0, 0.1, -0.1]), flat, flat]),
            "success": torch.tensor([[False], [False], [True]]),
            "failure_reason": torch.full((3, 1), int(Failure.NONE)),
        },
    }, [3])


# by hand, spacing 0.5 and scale 0.01:
# 1. progress 5 -> 4.9 m, level, goal 90 deg left, slopes (0.2, -0.4) weighted (1, 1/2)
# 2. 0.2 m away from the goal, rolled 0.6 rad (34 deg > 30: -500), heading straight at it, flat
# 3. the goal step: 0.2 m of progress, level, +500
EXPECTED = torch.tensor([
    (6000 * 0.1 + 45 * 2 - 0.4 * math.pi / 2 - 2.2 * (1 * 0.2 + 0.5 * 0.4)) / 5 * 0.01,
    ((6000 * -0.2 + 45 * (math.cos(0.6) ** 2 + 1)) / 5 - 500) * 0.01,
    ((6000 * 0.2 + 45 * 2) / 5 + 500) * 0.01,
])[:, None]


def test_terp_reward_matches_a_hand_computation():
    b = _reward_batch()
    nxt = b["next"]
    got = terp_reward(b["goal_vector"], nxt["goal_vector"], nxt["attitude"], nxt["elevation_patch"], nxt["success"],
                      nxt["failure_reason"] != 0, spacing=0.5, scale=0.01)
    assert torch.allclose(got, EXPECTED, atol=1e-4)
    # an env failure (here: stuck) costs the same 500 as the tilt
    failed = torch.tensor([[True], [False], [False]])
    got = terp_reward(b["goal_vector"], nxt["goal_vector"], nxt["attitude"], nxt["elevation_patch"], nxt["success"],
                      failed, spacing=0.5, scale=0.01)
    assert torch.allclose(got[0] - EXPECTED[0], torch.tensor([-5.0]), atol=1e-4)


def test_write_reward_fills_shaped_reward_and_leaves_the_env_reward():
    learner = _learner("algo.terp_patch_spacing=0.5")
    batch = _reward_batch().unsqueeze(0)  # [N=1, T=3], as the learner gives it
    batch["next", "reward"] = torch.zeros(1, 3, 1)
    learner.actor_update.write_reward(batch)
    assert torch.allclose(batch["next", "shaped_reward"], EXPECTED[None], atol=1e-4)
    assert torch.equal(batch["next", "reward"], torch.zeros(1, 3, 1))


# ---------------------------------------------------------------- actor, DDPG update, checkpoints
def test_actor_reads_the_patch_with_fixed_exploration_noise_and_deterministic_tanh_mean():
    learner = _learner()
    actor = learner.actor
    assert set(actor.in_keys) == {"policy_input", "goal_vector", "elevation_patch"}
    td = _transitions(8).exclude("next", "action")
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        action = actor(td.clone())["action"]
    loc, scale = actor.module[0].module(td["policy_input"], td["goal_vector"], td["elevation_patch"])
    assert torch.equal(scale, torch.full_like(loc, 0.3))
    assert torch.allclose(action, LOW + (HIGH - LOW) * (torch.tanh(loc) + 1) / 2, atol=1e-6)
    assert torch.allclose(DeterministicAction(actor, LOW, HIGH)(td.clone())["action"], action, atol=1e-6)
    with set_exploration_type(ExplorationType.RANDOM):
        sampled = actor(td.clone())["action"]
    assert not torch.allclose(sampled, action) and bool(((sampled >= LOW) & (sampled <= HIGH)).all())


def test_one_ddpg_step_moves_actor_critic_and_targets_and_fills_the_buffer():
    learner = _learner("algo.utd_ratio=0.25")
    update = learner.actor_update
    assert isinstance(update, TERPStyleUpdate) and not update.trains_critics and not update.constrained
    actor0, critic0 = _params(learner.actor), [p.clone() for p in update.critic_params]
    target0 = update.loss.target_actor_network_params.clone()
    metrics = update.step(_transitions(32))
    assert metrics["ddpg/buffer"] == 32 and metrics["ddpg/updates"] == 8  # utd_ratio 0.25
    assert all(math.isfinite(v) for v in metrics.values())
    assert any(not torch.equal(a, b) for a, b in zip(actor0, learner.actor.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(critic0, update.critic_params))
    target = update.loss.target_actor_network_params
    assert not bool((target == target0).all()) and not bool((target == update.loss.actor_network_params).all())


def test_ddpg_is_deterministic_and_its_checkpoint_restores_bit_exactly():
    first, second = _transitions(32, seed=1), _transitions(24, seed=2)
    a = _learner()
    torch.manual_seed(5)
    a.actor_update.step(first)
    saved = io.BytesIO()
    torch.save(a.state_dict(), saved)  # as a checkpoint does (a live state_dict shares the optimisers' tensors)
    saved.seek(0)
    state = torch.load(saved, weights_only=False)
    assert len(state["actor_update"]["buffer"]["contents"]) == 32
    b = _learner(seed=3)  # different initial weights: everything comes from the checkpoint
    b.load_state_dict(state)
    assert_same(b.state_dict(), state)
    again = _learner()
    torch.manual_seed(5)
    again.actor_update.step(first)
    for learner in (a, b, again):
        torch.manual_seed(7)
        learner.actor_update.step(second)
    assert_same(a.state_dict(), b.state_dict())
    assert_same(a.state_dict(), again.state_dict())


# ---------------------------------------------------------------- config
def test_config_composes_with_terp_defaults():
    cfg = compose_config("train", ["algo=terp_style"])
    assert "terp_style" in ALGORITHMS and cfg.algo.name.value == "terp_style"
    assert (cfg.tightening.kind.value, cfg.algo.route.value, cfg.algo.pursuit_prior) == ("none", "none", False)
    assert not (cfg.algo.use_embedding or cfg.algo.quasimetric_baseline or cfg.algo.shaping)


@pytest.mark.parametrize("override, message", [
    ("algo.target_tau=1.5", r"algo.target_tau must lie in \(0, 1\], got 1.5"),
    ("algo.replay_size=0", "algo.replay_size must be > 0, got 0"),
    ("algo.exploration_std=-0.1", "algo.exploration_std must be > 0, got -0.1"),
    ("algo.terp_patch_spacing=0", "algo.terp_patch_spacing must be > 0, got 0"),
])
def test_bad_values_fail_naming_the_key(override, message):
    with pytest.raises(ValueError, match=message):
        compose_config("train", ["algo=terp_style", override])


@pytest.mark.parametrize("override, message", [
    ("algo.pursuit_prior=true", "algo.pursuit_prior must be false"),
    ("tightening=pi", "tightening.kind must be none, got 'pi'"),
    ("algo.shaping=true", "algo.shaping must be false"),
])
def test_incompatible_settings_fail_naming_them(override, message):
    with pytest.raises(ValueError, match=message):
        _learner(override)


# ---------------------------------------------------------------- the whole pipeline
def test_smoke_training_writes_eval_json_and_resume_is_bitwise_equivalent(tmp_path):
    base = ["algo=terp_style", "experiment=smoke", "logger=none", "eval.episodes=1"]
    out = run(compose_config("train", [*base, "iterations=2"]), tmp_path / "straight")
    assert out["status"] == "completed" and out["iterations"] == 2 and out["frames"] > 0
    record = json.loads((tmp_path / "straight" / "eval.json").read_text())
    assert {"success_rate", "violation_rate"} <= set(record["metrics"])
    run(compose_config("train", [*base, "iterations=1"]), tmp_path / "split")
    run(compose_config("train", [*base, "iterations=2", f"resume={tmp_path / 'split'}"]), tmp_path / "split")

    def learner_state(run_dir):
        return torch.load(Path(run_dir) / "checkpoints" / "latest.pt", weights_only=False)["learner"]

    straight = learner_state(tmp_path / "straight")
    assert len(straight["actor_update"]["buffer"]["contents"]) == out["frames"]
    assert_same(straight, learner_state(tmp_path / "split"))
