"""End-to-end training throughput of the QuasiNav agent on each backend, where the time goes, and the
policy + features inference rate at batch 1 on one thread, through the TorchRL actor and through the
deterministic deployment chain (route lookup included; the route is planned once per episode and that is
timed in collection).

    python scripts/bench_train.py --iterations 3 --num-envs 16 --max-steps 200

Both backends train the same config (hill, quasinav, full) in one run. Last line:
``train_frames_per_s_twin_over_pybullet: <value>``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from quasinav.agent import collect_episodes
from quasinav.config.compose import compose_config
from quasinav.training.loop import build, iteration_seed

PARTS = ("time/collect_s", "time/gae_s", "time/actor_s", "time/critics_s", "time/quasimetric_s")


def train_throughput(backend: str, args) -> tuple[float, dict]:
    cfg = compose_config("train", [f"env={backend}", f"env.num_envs={args.num_envs}",
                                   f"env.max_steps={args.max_steps}"])
    env, learner = build(cfg)
    frames, totals = 0, dict.fromkeys(PARTS, 0.0)
    start = time.perf_counter()
    for iteration in range(1, args.iterations + 1):
        torch.manual_seed(iteration_seed(0, iteration))
        env.set_seed(iteration_seed(0, iteration))
        t0 = time.perf_counter()
        batch, mask = collect_episodes(env, learner.policy, cfg.env.max_steps, on_reset=learner.begin_episodes)
        totals["time/collect_s"] += time.perf_counter() - t0
        metrics = learner.update(batch, mask)
        for key in PARTS[1:]:
            totals[key] += metrics[key]
        frames += int(mask.sum())
    elapsed = time.perf_counter() - start
    env.close()
    return frames / elapsed, {k: v / elapsed for k, v in totals.items()}


def inference_rates(args) -> dict[str, float]:
    """Calls per second of features + policy at batch 1: the TorchRL actor and the deployment chain."""
    cfg = compose_config("train", ["env.num_envs=1"])
    env, learner = build(cfg)
    td = env.reset()
    learner.begin_episodes(env)  # the route is planned once per episode, not per step
    features = env.transform  # f(s), observation and quasimetric inputs, as applied after every step
    rates = {}
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for name, policy in (("torchrl actor", learner.policy), ("deployment chain", learner.deployment_policy())):
            for _ in range(20):
                policy(features(td))
            t0 = time.perf_counter()
            for _ in range(args.inference_calls):
                policy(features(td))
            rates[name] = args.inference_calls / (time.perf_counter() - t0)
    env.close()
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--max-steps", type=int, default=200)
    parser.add_argument("--inference-calls", type=int, default=2000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, 1 thread; "
          f"{args.iterations} iterations x {args.num_envs} envs x <= {args.max_steps} steps per backend")
    rates = {}
    for backend in ("twin", "pybullet"):
        rate, shares = train_throughput(backend, args)
        rates[backend] = rate
        parts = ", ".join(f"{k.split('/')[1][:-2]} {100 * v:.0f}%" for k, v in shares.items())
        print(f"{backend:>8}: {rate:8.0f} training frames/s  ({parts} of wall time)")
    for name, rate in inference_rates(args).items():
        print(f"features + policy ({name}) at batch 1, 1 thread: {rate:.0f} Hz (goal >= 1000 Hz)")
    print(f"train_frames_per_s_twin_over_pybullet: {rates['twin'] / rates['pybullet']:.2f}")


if __name__ == "__main__":
    main()
