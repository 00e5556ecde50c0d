"""Env-steps/s of the torch twin (batch 1, 256, 4096) and of the PyBullet Husky, in one run, with ratios.

Both backends run with the paper's feature transform (``TerrainFeatures``) on the ``hill`` scenario
(its default maps and `EnvSettings()` patch), under fixed random actions, through ``step_and_maybe_reset``
(finished episodes are reset, as in a collector). The twin draws its episodes from ``--maps`` stacked maps.
The last line is ``twin_over_pybullet_ratio_4096: <value>`` (twin at batch 4096 over PyBullet at batch 1).

Usage:
    python scripts/bench_twin.py [--threads 1] [--device cpu] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import torch
from torchrl.envs import TransformedEnv

from quasinav.analysis.reports import script_command
from quasinav.envs import HuskyTerrainEnv
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.transforms import TerrainFeatures


def steps_per_second(env, seconds: float, warmup: int = 3) -> tuple[float, int]:
    """Env-steps/s of ``env`` (batch size times steps over wall time) and the number of steps timed."""
    n = env.batch_size.numel()
    g = torch.Generator().manual_seed(0)
    lo, hi = env.action_spec.space.low, env.action_spec.space.high
    action = (lo + (hi - lo) * torch.rand(lo.shape, generator=g)).to(env.device)
    td = env.reset()
    for _ in range(warmup):
        _, td = env.step_and_maybe_reset(td.set("action", action))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, td = env.step_and_maybe_reset(td.set("action", action))
        steps += 1
    if env.device.type == "cuda":
        torch.cuda.synchronize()
    return n * steps / (time.perf_counter() - start), steps


def with_features(env):
    return TransformedEnv(env, TerrainFeatures.for_env(env))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seconds", type=float, default=3.0, help="timed wall time per configuration")
    parser.add_argument("--maps", type=int, default=8)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"command: {script_command(__file__, argv)}")
    print(f"machine: {platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"1-min load average {os.getloadavg()[0]:.1f} at the start; torch {torch.__version__}, "
          f"torch threads {torch.get_num_threads()}, twin device {args.device}")
    print("| backend | batch | features | env-steps/s | steps timed |")
    print("|---|---|---|---|---|")
    rates = {}
    for batch in (1, 256, 4096):
        for features in (False, True):
            env = TwinTerrainEnv("hill", num_envs=batch, seed=0, num_maps=args.maps, device=args.device)
            rate, steps = steps_per_second(with_features(env) if features else env, args.seconds)
            rates["twin", batch, features] = rate
            print(f"| twin ({args.maps} maps) | {batch} | {'yes' if features else 'no'} | {rate:,.0f} | {steps} |")
    for features in (False, True):
        env = HuskyTerrainEnv("hill", num_envs=1, seed=0)
        rate, steps = steps_per_second(with_features(env) if features else env, args.seconds)
        rates["pybullet", 1, features] = rate
        env.close()
        print(f"| PyBullet HuskyTerrainEnv | 1 | {'yes' if features else 'no'} | {rate:,.0f} | {steps} |")
    print()
    print("| twin batch | twin / PyBullet (features) | twin / PyBullet (no features) |")
    print("|---|---|---|")
    for batch in (1, 256, 4096):
        print(f"| {batch} | {rates['twin', batch, True] / rates['pybullet', 1, True]:.1f} | "
              f"{rates['twin', batch, False] / rates['pybullet', 1, False]:.1f} |")
    print(f"twin_over_pybullet_ratio_4096: {rates['twin', 4096, True] / rates['pybullet', 1, True]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
