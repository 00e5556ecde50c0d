"""The torch twin on a GPU: env-steps/s with the feature transforms, and one training iteration's frames/s.

Builds ``TwinTerrainEnv`` (``hill``, ``--maps`` stacked maps) with ``TerrainFeatures`` at ``--num-envs`` on
``--device`` and times ``step_and_maybe_reset`` under fixed random actions (as ``scripts/bench_twin.py``).
Then builds the training env and learner with :func:`quasinav.training.loop.build` from the composed
``train`` config (``env.device=<device>``, ``env.num_envs``, ``env.max_steps``, ``algo.route=none``: the
route planner runs one Dijkstra per distinct goal, which at 4,096 random goals is a CPU job of its own; add
``--override`` to change any of them) and times one iteration, collection plus update, as the loop does.
The learner's networks live on the CPU, so a ``DeviceCastTransform`` hands the env's outputs to it.

Prints ``name: value`` lines; the last is ``twin_<device>_steps_per_s_<num_envs>: <value>``.

    python scripts/gpu_check.py                                 # cuda, 4096 envs
    python scripts/gpu_check.py --device cpu --num-envs 64     # the same checks on the CPU
"""

from __future__ import annotations

import argparse
import sys
import time

import torch
from torchrl.envs import DeviceCastTransform

from bench_twin import steps_per_second, with_features
from quasinav.agent import collect_episodes
from quasinav.analysis.reports import script_command
from quasinav.config.compose import compose_config
from quasinav.envs import TwinTerrainEnv
from quasinav.agent.collect import derived_seed
from quasinav.training.loop import build


def training_iteration(device: str, num_envs: int, max_steps: int, overrides: list[str]) -> tuple[int, float]:
    """Frames and seconds of one training iteration (collect whole episodes, one learner update)."""
    cfg = compose_config("train", [f"env.device={device}", f"env.num_envs={num_envs}", f"env.max_steps={max_steps}",
                                   "algo.route=none", *overrides])
    env, learner = build(cfg)
    if env.device != torch.device("cpu"):
        env.append_transform(DeviceCastTransform("cpu"))
    seed = derived_seed(cfg.seed, 1)
    torch.manual_seed(seed)
    env.set_seed(seed)
    start = time.perf_counter()
    batch, mask = collect_episodes(env, learner.policy, cfg.env.max_steps, on_reset=learner.begin_episodes)
    learner.update(batch, mask)
    seconds = time.perf_counter() - start
    env.close()
    return int(mask.sum()), seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--num-envs", type=int, default=4096)
    parser.add_argument("--seconds", type=float, default=3.0, help="timed wall time of the env steps")
    parser.add_argument("--maps", type=int, default=8)
    parser.add_argument("--max-steps", type=int, default=100, help="episode cap of the training iteration")
    parser.add_argument("--override", action="append", default=[], help="extra train-config override (repeatable)")
    args = parser.parse_args(argv)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda needs a CUDA device (torch.cuda.is_available() is False)")
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu"
    print(f"command: {script_command(__file__, argv)}")
    print(f"device: {device} ({name}), torch {torch.__version__}, torch threads {torch.get_num_threads()}")

    frames, seconds = training_iteration(args.device, args.num_envs, args.max_steps, args.override)
    print(f"train_iteration_frames: {frames}")
    print(f"train_iteration_s: {seconds:.2f}")
    print(f"train_frames_per_s_{device.type}_{args.num_envs}: {frames / seconds:.0f}")

    env = TwinTerrainEnv("hill", num_envs=args.num_envs, seed=0, num_maps=args.maps, device=device)
    rate, steps = steps_per_second(with_features(env), args.seconds)
    print(f"twin_steps_timed: {steps}")
    print(f"twin_{device.type}_steps_per_s_{args.num_envs}: {rate:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
