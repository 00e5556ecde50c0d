"""Throughput of HuskyTerrainEnv (TorchRL, with TerrainFeatures) against a bare loop over the same PyBullet worlds.

The bare loop calls :meth:`HuskyWorld.step` (the same physics substeps and yaw-rate loop) on worlds built
from the same maps, from the same starts, with the same actions and a constant soil, resetting a world
where the env's episode ended (same start pose), and nothing else:
the ratio is what TorchRL wrapping, sensing, features, soil writes and cost bookkeeping cost. Env and
bare runs alternate ``--repeats`` times; the medians are reported. Every figure is measured in this run.

    python scripts/bench_env.py --scenario undulating --num-envs 4 --steps 200 --repeats 3 --torch-threads 1
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch
from torchrl.envs import TransformedEnv

from quasinav.envs import HuskyTerrainEnv, HuskyWorld
from quasinav.transforms import TerrainFeatures


def actions(steps: int, n: int, seed: int) -> torch.Tensor:
    """Forward speed in [0, 0.6] m/s and yaw rate in [-1, 1] rad/s: wanders without leaving the map."""
    g = torch.Generator().manual_seed(seed)
    return torch.rand(steps, n, 2, generator=g) * torch.tensor([0.6, 2.0]) - torch.tensor([0.0, 1.0])


class PhysicsClock:
    """Wraps each world's ``step`` to time the physics inside the env run (same run, same machine load)."""

    def __init__(self, worlds):
        self.seconds = 0.0
        for world in worlds:
            world.step = self._timed(world.step)

    def _timed(self, step):
        def timed(v, w):
            start = time.perf_counter()
            row = step(v, w)
            self.seconds += time.perf_counter() - start
            return row

        return timed


def run_env(env, acts, clock: PhysicsClock) -> tuple[float, float, list[tuple[int, int]]]:
    """Seconds for ``acts`` via ``step_and_maybe_reset``, of them in physics, and the (step, env) of episode ends."""
    td = env.reset()
    ends = []
    clock.seconds = 0.0
    start = time.perf_counter()
    for t, a in enumerate(acts):
        td["action"] = a
        out, td = env.step_and_maybe_reset(td)
        ends += [(t, i) for i in out["next", "done"].reshape(-1).nonzero().reshape(-1).tolist()]
    return time.perf_counter() - start, clock.seconds, ends


def run_bare(worlds, poses, acts, ends) -> float:
    """Seconds for the same physics: ``acts`` on ``worlds``, resetting a world where the env's episode ended."""
    soil = ([0.45] * 4, [0.07] * 4)  # grass
    for world, pose in zip(worlds, poses):
        world.reset(pose, 0, *soil)
    rows, resets = acts.tolist(), {}
    for t, i in ends:
        resets.setdefault(t, []).append(i)
    start = time.perf_counter()
    for t, step in enumerate(rows):
        for world, (v, w) in zip(worlds, step):
            world.step(v, w)
        for i in resets.get(t, ()):
            worlds[i].reset(poses[i], 0, *soil)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="undulating")
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=200, help="agent steps per env per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads (PyBullet uses one)")
    args = parser.parse_args()
    torch.set_num_threads(args.torch_threads)

    base = HuskyTerrainEnv(args.scenario, num_envs=args.num_envs, seed=args.seed, max_steps=args.steps + 1)
    env = TransformedEnv(base, TerrainFeatures.for_env(base))
    worlds = [HuskyWorld(base.maps, base.physics, base.settings.control_dt, base.robot) for _ in range(args.num_envs)]
    start = base.reset()["pose"]  # the env's episode starts, (x, y, z, yaw)
    ground = base.maps.height(start[:, :2], base.map_ids)
    poses = torch.stack([start[:, 0], start[:, 1], ground, start[:, 3]], dim=-1).tolist()
    acts = actions(args.steps, args.num_envs, args.seed)

    load = os.getloadavg()
    clock = PhysicsClock(base.worlds)
    env_times, physics_share, bare_times, ends = [], [], [], 0
    for _ in range(args.repeats):
        t, physics, episode_ends = run_env(env, acts, clock)
        env_times.append(t)
        physics_share.append(physics / t)
        ends += len(episode_ends)
        bare_times.append(run_bare(worlds, poses, acts, episode_ends))
    frames = args.steps * args.num_envs
    env_rate = frames / statistics.median(env_times)
    bare_rate = frames / statistics.median(bare_times)
    print(f"scenario: {args.scenario}  num_envs: {args.num_envs}  steps/env/repeat: {args.steps}  "
          f"repeats: {args.repeats}  substeps/agent step: {worlds[0].substeps}  "
          f"torch threads: {torch.get_num_threads()}")
    print(f"1-min load average: {load[0]:.2f} before, {os.getloadavg()[0]:.2f} after (machine cores: {os.cpu_count()})")
    print(f"episode ends during env runs (replayed as resets in the bare runs): {ends}")
    print(f"env agent-steps/s (median): {env_rate:.1f}  runs: {', '.join(f'{frames / t:.1f}' for t in env_times)}")
    print(f"bare agent-steps/s (median): {bare_rate:.1f}  runs: {', '.join(f'{frames / t:.1f}' for t in bare_times)}")
    print(f"env overhead per agent step: {1e3 * (1 / env_rate - 1 / bare_rate):.3f} ms")
    print(f"physics share of the env's step time, timed inside the env runs (median): "
          f"{statistics.median(physics_share):.3f}  runs: {', '.join(f'{s:.3f}' for s in physics_share)}")
    print(f"env_over_bare_ratio: {env_rate / bare_rate:.3f}")


if __name__ == "__main__":
    main()
