"""Training pipeline: smoke runs per algorithm, resume equivalence, preemption, corrupt checkpoints, eval."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from quasinav.training.checkpoint import CheckpointError
from quasinav.config.compose import compose_config
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.evaluation.held_out import evaluate_policy, held_out_episodes
from quasinav.planning import oracle_plan, path_energy
from quasinav.training.run_logger import read_metrics
from quasinav.training.loop import build, run
from reference_checks import assert_same

SMOKE = ["experiment=smoke", "logger=csv"]


@pytest.mark.parametrize("algo", ["quasinav", "cpo", "ppo_lag", "ppo"])
def test_smoke_training_of_each_algorithm(algo, tmp_path):
    cfg = compose_config("train", [*SMOKE, f"algo={algo}"])
    out = run(cfg, tmp_path)
    assert out["status"] == "completed" and out["iterations"] == 2 and out["frames"] > 0
    metrics = read_metrics(tmp_path / "metrics.csv")
    assert len(metrics["train/episode_return"]) == 2
    assert ("cpo/case" in metrics) == (algo in ("quasinav", "cpo"))
    assert ("quasimetric/loss_segment" in metrics) == (algo == "quasinav")  # its segment fit (conf/algo/quasinav.yaml)
    assert (tmp_path / "eval.json").exists() and (tmp_path / "checkpoints" / "latest.pt").exists()
    assert set(out["eval"]["metrics"]) >= {"success_rate", "energy_per_straight_m", "violation_rate"}


def test_contrastive_embedding_loss_and_other_heads_train(tmp_path):
    world = ["quasimetric.frame=world"]  # the losses that compare random pairs
    for k, extra in enumerate([[*world, "quasimetric.loss=contrastive", "quasimetric=asym_norm"], ["quasimetric=sum"],
                               [*world, "quasimetric.loss=cost"]]):
        out = run(compose_config("train", [*SMOKE, "iterations=1", *extra]), tmp_path / str(k))
        assert out["status"] == "completed"


def _learner_state(run_dir):
    return torch.load(Path(run_dir) / "checkpoints" / "latest.pt", weights_only=False)["learner"]


def test_resume_is_bitwise_equivalent(tmp_path):
    base = [*SMOKE, "checkpoint_every=2", "eval.episodes=1"]
    run(compose_config("train", [*base, "iterations=4"]), tmp_path / "straight")
    run(compose_config("train", [*base, "iterations=2"]), tmp_path / "split")
    run(compose_config("train", [*base, "iterations=4", f"resume={tmp_path / 'split'}"]), tmp_path / "split")
    assert_same(_learner_state(tmp_path / "straight"), _learner_state(tmp_path / "split"))
    straight = read_metrics(tmp_path / "straight" / "metrics.csv")["train/episode_return"]
    split = read_metrics(tmp_path / "split" / "metrics.csv")["train/episode_return"]
    assert straight == split


def test_resume_refuses_corrupt_or_mismatched_checkpoints(tmp_path):
    run(compose_config("train", [*SMOKE, "iterations=1", "eval.episodes=1"]), tmp_path)
    with pytest.raises(CheckpointError, match="another configuration"):
        run(compose_config("train", [*SMOKE, "iterations=2", "algo.hidden=64", f"resume={tmp_path}"]), tmp_path)
    ckpt = tmp_path / "checkpoints" / "latest.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        run(compose_config("train", [*SMOKE, "iterations=2", f"resume={tmp_path}"]), tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        run(compose_config("train", [*SMOKE, f"resume={tmp_path / 'nowhere'}"]), tmp_path / "x")


@pytest.mark.slow
def test_sigterm_writes_a_checkpoint_and_exits_cleanly(tmp_path):
    env = dict(os.environ, WANDB_MODE="disabled")
    cmd = [sys.executable, "-m", "quasinav.cli.train", *SMOKE, "iterations=500", "checkpoint_every=1000",
           f"hydra.run.dir={tmp_path}"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 240
    while not (tmp_path / "metrics.csv").exists() or len((tmp_path / "metrics.csv").read_text().splitlines()) < 3:
        assert time.time() < deadline and proc.poll() is None, proc.stdout.read() if proc.poll() is not None else ""
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, output
    assert "SIGTERM after iteration" in output
    state = torch.load(tmp_path / "checkpoints" / "latest.pt", weights_only=False)
    assert 1 <= state["meta"]["iteration"] < 500
    assert not (tmp_path / "eval.json").exists()


def _undercut_bound(sc, plan) -> float:
    """The lowest energy / grid-optimal ratio a follower of ``plan`` can reach on ``sc``.

    It drives at most the oracle's nominal speed (energy per metre, (P_base + k_v v^2) / v, only grows as it
    slows; its acceleration and turning power are >= 0), so it can undercut the grid route only (a) by cutting
    its corners: a route restricted to the 16 grid headings is at most 1 / cos(atan(1/2) / 2) (2.7 %) longer
    than the chords it approximates (atan(1/2) is the widest angle between neighbouring headings), and (b) by
    the parts of the route it never drives: the route starts at the node nearest the start (within the first
    edge) and ends on the goal, but the episode ends on entering the goal circle.
    """
    near_goal = np.linalg.norm(plan.waypoints - np.asarray(sc.goal), axis=-1) <= sc.goal_radius + sc.terrain.resolution
    tail = plan.waypoints[max(int(np.argmax(near_goal)) - 1, 0):]
    skipped = path_energy(sc, plan.waypoints[:2]) + path_energy(sc, tail)
    return math.cos(math.atan(0.5) / 2) * (1 - skipped / plan.energy)


def test_eval_of_the_scripted_oracle_follower_gives_ratio_near_one(tmp_path):
    cfg = compose_config("train", ["eval.episodes=3", "eval.backend=twin", "scenario=undulating"])
    plan = lambda sc: oracle_plan(sc.terrain, sc.start, sc.goal, sc)  # noqa: E731
    record = evaluate_policy(cfg, lambda sc: OraclePursuitPolicy([plan(sc).waypoints]), tmp_path)
    m = record["metrics"]
    assert m["success_rate"] == 1.0 and m["violation_rate"] < 0.01
    for sc, row in zip(held_out_episodes(cfg), record["per_episode"]):
        # above: turning, speed changes and tracking error cost extra (measured 1.04-1.11 on these episodes)
        assert _undercut_bound(sc, plan(sc)) <= row["oracle_energy_ratio"] < 1.2
    assert m["route_agreement"] > 0.9
    assert (tmp_path / "eval.json").exists() and (tmp_path / "eval_trajectory.png").stat().st_size > 10_000


def test_held_out_episodes_are_fixed_and_disjoint_from_training_maps():
    cfg = compose_config("train", ["eval.episodes=3"])
    a, b = held_out_episodes(cfg), held_out_episodes(cfg)
    assert [e.start for e in a] == [e.start for e in b] and [e.seed for e in a] == [1000, 1001, 1002]
    assert min(e.seed for e in a) >= cfg.scenario.train_maps


def test_reverse_evaluation_drives_the_same_pairs_goal_to_start_priced_by_their_own_oracle(tmp_path):
    forward = compose_config("train", ["eval.episodes=2", "eval.backend=twin"])
    backward = compose_config("train", ["eval.episodes=2", "eval.backend=twin", "eval.reverse=true"])
    for a, b in zip(held_out_episodes(forward), held_out_episodes(backward)):
        assert a.seed == b.seed and a.start == b.goal and a.goal == b.start
    plan = lambda sc: oracle_plan(sc.terrain, sc.start, sc.goal, sc)  # noqa: E731
    follow = lambda sc: OraclePursuitPolicy([plan(sc).waypoints])  # noqa: E731
    there = evaluate_policy(forward, follow, tmp_path / "forward")
    back = evaluate_policy(backward, follow, tmp_path / "backward")
    assert back["reverse"] and not there["reverse"]
    # the hill is asymmetric: each direction has its own optimum, and the follower stays near it both ways
    assert all(abs(x["oracle_energy_J"] - y["oracle_energy_J"]) > 1.0
               for x, y in zip(there["per_episode"], back["per_episode"]))
    assert all(0.9 < row["oracle_energy_ratio"] < 1.2 for row in back["per_episode"])


def test_build_uses_training_maps_and_policy_acts_within_bounds():
    cfg = compose_config("train", [*SMOKE])
    env, learner = build(cfg)
    td = env.reset()
    with pytest.raises(RuntimeError, match="plan"):
        learner.policy(td.clone())
    learner.begin_episodes(env)
    td = learner.policy(td)
    low, high = env.action_spec.space.low, env.action_spec.space.high
    assert ((td["action"] >= low) & (td["action"] <= high)).all()
    assert len(env.base_env.maps.scenarios) == cfg.scenario.train_maps
    env.close()


def test_learned_route_without_a_quasimetric_is_refused():
    cfg = compose_config("train", [*SMOKE, "algo.route=learned", "ablation=no_embedding"])
    with pytest.raises(ValueError, match="algo.route=learned plans with the quasimetric"):
        build(cfg)


def test_shaping_pays_progress_on_the_route_cost_and_nothing_for_standing_still():
    cfg = compose_config("train", [*SMOKE, "algo.route=oracle", "algo.shaping_weight=2.0"])
    env, learner = build(cfg)
    from quasinav.agent import collect_episodes

    batch, mask = collect_episodes(env, learner.policy, 40, on_reset=learner.begin_episodes)
    env.close()
    still = batch.clone()
    still["next", "pose"] = still["pose"].clone()  # a batch in which nobody moved
    for td in (batch, still):
        learner._prepare(td, mask)
    progress = batch["route_cost"] - batch["next", "route_cost"]
    torch.testing.assert_close(batch["next", "shaped_reward"], batch["next", "reward"] + 2.0 * progress)
    assert progress.abs().sum() > 0
    torch.testing.assert_close(still["next", "shaped_reward"], still["next", "reward"])


def test_deployment_chain_acts_like_the_deterministic_torchrl_policy():
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    cfg = compose_config("train", [*SMOKE])
    env, learner = build(cfg)
    td = env.reset()
    learner.begin_episodes(env)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        expected = learner.policy(td.clone())["action"]
        got = learner.deployment_policy()(td.clone())["action"]
    env.close()
    torch.testing.assert_close(got, expected)
    assert expected.abs().sum() > 0
