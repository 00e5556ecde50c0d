"""The training loop's fast paths against the straightforward computations they replace: collection without
copies against a rollout that clones every step, the critics' tensor minibatch loop against the TensorDict one,
and the reuse of the collected policy inputs against recomputing them."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from quasinav.agent import collect_episodes
from quasinav.agent.critic_update import CriticUpdate
from quasinav.agent.networks import make_critic
from quasinav.config.compose import compose_config
from quasinav.envs.sensing import PATCH_KEYS
from quasinav.safe.critics import critic_mse
from quasinav.training.loop import build

SMOKE = ["experiment=smoke", "logger=none"]


def _assert_same_tensordict(got, expected):
    assert set(got.keys(True, True)) == set(expected.keys(True, True))
    for key in expected.keys(True, True):
        assert torch.equal(got[key], expected[key]), key


def _cloning_rollout(env, policy, steps, on_reset):
    """The reference: every step cloned as it comes (nothing a later step does can reach a stored one)."""
    td = env.reset()
    on_reset(env)
    stored = []
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        for _ in range(steps):
            td = env.step(policy(td))
            stored.append(td.clone())
            td = step_mdp(td)
    return torch.stack(stored, dim=1)


def test_collection_without_copies_gives_the_batch_of_a_cloning_rollout():
    env, learner = build(compose_config("train", SMOKE))
    steps = 8  # shorter than the smoke episodes (20 steps): no env is done, every step is collected
    env.set_seed(3)
    torch.manual_seed(3)
    expected = _cloning_rollout(env, learner.policy, steps, learner.begin_episodes)
    env.set_seed(3)
    torch.manual_seed(3)
    batch, mask = collect_episodes(env, learner.policy, steps, on_reset=learner.begin_episodes)
    assert mask.shape == expected.shape and mask.all() and not expected["next", "done"].any()
    _assert_same_tensordict(batch, expected)
    env.set_seed(3)
    torch.manual_seed(3)
    lean, _ = learner.collect(env, steps)
    env.close()
    _assert_same_tensordict(lean, expected.exclude(*PATCH_KEYS, *(("next", k) for k in PATCH_KEYS)))


def _flat_batch(n=300, seed=0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict({"policy_input": torch.randn(n, 5, generator=g), "route_cost": torch.rand(n, 1, generator=g),
                       "value_target": torch.randn(n, 1, generator=g),
                       "cost_value_target": torch.rand(n, 1, generator=g)}, [n])


def _critics(seed=0):
    torch.manual_seed(seed)
    return make_critic("policy_input", 5, 16, "state_value", "route_cost"), make_critic("policy_input", 5, 16,
                                                                                        "cost_value")


def test_critic_tensor_loop_equals_the_tensordict_loop():
    flat = _flat_batch()
    critic, cost_critic = _critics()
    torch.manual_seed(7)
    metrics = CriticUpdate(critic, cost_critic, lr=1e-2, epochs=3, minibatch_size=64).step(flat)
    # the reference: TensorDict minibatches gathered one by one, critics called as TensorDictModules
    ref_critic, ref_cost_critic = _critics()
    optim = torch.optim.Adam([*ref_critic.parameters(), *ref_cost_critic.parameters()], lr=1e-2)
    torch.manual_seed(7)
    for _ in range(3):
        perm = torch.randperm(len(flat))
        for start in range(0, len(flat), 64):
            mb = flat[perm[start:start + 64]]
            loss, ev = critic_mse(mb, ref_critic, "state_value", "value_target")
            cost_loss, cost_ev = critic_mse(mb, ref_cost_critic, "cost_value", "cost_value_target")
            optim.zero_grad()
            (loss + cost_loss).backward()
            optim.step()
    for got, expected in zip([*critic.parameters(), *cost_critic.parameters()],
                             [*ref_critic.parameters(), *ref_cost_critic.parameters()], strict=True):
        torch.testing.assert_close(got, expected, rtol=1e-6, atol=1e-7)
    assert metrics == pytest.approx({"critic/loss": loss.item(), "critic/explained_variance": ev.item(),
                                     "critic/cost_loss": cost_loss.item(),
                                     "critic/cost_explained_variance": cost_ev.item()}, rel=1e-5)


def test_critic_update_refuses_a_critic_with_two_outputs():
    from tensordict.nn import TensorDictModule

    two = TensorDictModule(torch.nn.Linear(3, 2), in_keys=["x"], out_keys=["a"])
    two.out_keys = ["a", "b"]
    with pytest.raises(ValueError, match=r"one value, this one writes \['a', 'b'\]"):
        CriticUpdate(two, lr=1e-3, epochs=1, minibatch_size=4)


@pytest.mark.parametrize("overrides", [[], ["ablation=no_embedding"]])
def test_prepare_reuses_the_collected_inputs_and_matches_recomputing_them(overrides):
    env, learner = build(compose_config("train", [*SMOKE, *overrides]))
    batch, mask = learner.collect(env, 12)
    env.close()
    keys = learner.input_keys
    expected = batch.exclude(*keys, *(("next", k) for k in keys)).clone()
    for td in (expected, expected["next"]):  # every input computed from its own observations
        learner._write_inputs(td)
    computed, write = [], learner._write_inputs
    learner._write_inputs = lambda td: (computed.append(td.batch_size), write(td))
    learner._prepare(batch, mask)  # reuses s's inputs, shifts them to s' and computes only the last step's
    assert computed == [batch.batch_size[:1]]
    for key in keys:  # to float precision: a network's output rounds differently at another batch size
        torch.testing.assert_close(batch[key], expected[key])
        torch.testing.assert_close(batch["next", key], expected["next", key])


def test_bench_train_ends_with_the_inference_rate_and_the_ratio_to_the_bare_twin():
    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, str(root / "scripts" / "bench_train.py"), "--num-envs", "2", "--max-steps", "5",
           "--iterations", "1", "--compare-envs", "0", "--inference-runs", "1", "--inference-calls", "20"]
    env = dict(os.environ, PYTHONPATH=str(root), WANDB_MODE="disabled")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, timeout=300).stdout.splitlines()
    assert re.fullmatch(r"inference_hz_batch1: \d+", out[-2]) and float(out[-2].split()[1]) > 0
    assert re.fullmatch(r"train_over_twin_steps_ratio_2: \d+\.\d{3}", out[-1]) and float(out[-1].split()[1]) > 0
    assert any(line.startswith("training loop (twin, 2 envs):") and "critics" in line for line in out)
