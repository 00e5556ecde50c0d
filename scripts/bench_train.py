"""End-to-end training throughput of the QuasiNav agent against the bare twin, where the time goes, and the
deployment chain's inference rate at batch 1 on one thread.

    python scripts/bench_train.py                       # 2 iterations x 256 envs x <= 200 steps (the issue's)
    python scripts/bench_train.py --num-envs 16 --compare-envs 0 --inference-runs 1   # a quick look

In one run, on one torch thread, on the hill training maps:

* the training loop (``quasinav.training.loop``'s iteration: reseed, :meth:`Learner.collect`, update) on the
  twin at ``--num-envs`` envs, with the share of its wall time each part takes;
* the bare twin with the feature transforms (``TwinTerrainEnv`` + ``TerrainFeatures``, as
  ``scripts/bench_twin.py`` steps it) under a uniform random policy at the same envs and max steps, timed
  before every training iteration and after the last (the ratio uses all of them: on a shared machine a
  change of load shows in the runs listed instead of in the ratio);
* with ``--compare-envs N`` (0 skips it): training frames/s of the twin over PyBullet at N envs;
* the deployment chain (:meth:`Learner.deployment_policy`: route lookup, quasimetric features, actor mean)
  on an observation with its features, median of ``--inference-runs`` runs, and, for reference, the feature
  transforms + the chain (what a robot runs per control step) and the TorchRL actor.

The last two lines are ``inference_hz_batch1: <Hz>`` and ``train_over_twin_steps_ratio_<envs>: <value>``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, RandomPolicy, set_exploration_type

from quasinav.agent.env_factory import env_settings
from quasinav.config.compose import compose_config
from quasinav.envs import TwinTerrainEnv
from quasinav.agent.collect import derived_seed
from quasinav.training.loop import build
from quasinav.transforms import TerrainFeatures

PARTS = ("time/collect_s", "time/gae_s", "time/actor_s", "time/critics_s", "time/quasimetric_s")


def _train_config(backend: str, num_envs: int, max_steps: int):
    return compose_config("train", [f"env={backend}", f"env.num_envs={num_envs}", f"env.max_steps={max_steps}"])


def train_throughput(backend: str, num_envs: int, max_steps: int, iterations: int,
                     between=None) -> tuple[float, dict]:
    """Training frames/s (real steps over the training's wall time) and each part's share of it; ``between()``
    runs before each iteration, outside the timing."""
    cfg = _train_config(backend, num_envs, max_steps)
    torch.manual_seed(cfg.seed)
    env, learner = build(cfg)
    frames, elapsed, totals = 0, 0.0, dict.fromkeys(PARTS, 0.0)
    for iteration in range(1, iterations + 1):
        if between is not None:
            between()
        start = time.perf_counter()
        seed = derived_seed(cfg.seed, iteration)
        torch.manual_seed(seed)
        env.set_seed(seed)
        batch, mask = learner.collect(env, cfg.env.max_steps)
        totals["time/collect_s"] += time.perf_counter() - start
        metrics = learner.update(batch, mask)
        for key in PARTS[1:]:
            totals[key] += metrics[key]
        frames += int(mask.sum())
        elapsed += time.perf_counter() - start
    env.close()
    return frames / elapsed, {k: v / elapsed for k, v in totals.items()}


class BareTwin:
    """The bare twin + feature transforms over the training maps (``TwinTerrainEnv`` + ``TerrainFeatures``)
    under a uniform random policy; each :meth:`run` steps all envs ``max_steps`` times (finished episodes reset,
    as in ``scripts/bench_twin.py``) and records the env-steps/s."""

    def __init__(self, num_envs: int, max_steps: int):
        cfg = _train_config("twin", num_envs, max_steps)
        env, _ = build(cfg)  # for the training maps
        scenarios = env.base_env.maps.scenarios
        env.close()
        twin = TwinTerrainEnv(scenarios, num_envs, cfg.seed, max_steps=max_steps, random_start_goal=True,
                              **env_settings(cfg.env, "twin"))
        self.env = TransformedEnv(twin, TerrainFeatures(twin.patch_resolution))
        self.policy = RandomPolicy(self.env.action_spec)
        self.steps, self.rates = num_envs * max_steps, []

    def run(self) -> None:
        td = self.env.reset()
        start = time.perf_counter()
        for _ in range(self.steps // self.env.batch_size[0]):
            _, td = self.env.step_and_maybe_reset(self.policy(td))
        self.rates.append(self.steps / (time.perf_counter() - start))

    def rate(self) -> float:
        """Env-steps/s over all runs (total steps over total time)."""
        return len(self.rates) / sum(1 / r for r in self.rates)


def inference_rates(calls: int, runs: int) -> dict[str, list[float]]:
    """Calls per second at batch 1 of the deployment chain, of the feature transforms + the chain and of the
    TorchRL actor (route planned once per episode, as in collection)."""
    cfg = compose_config("train", ["env.num_envs=1"])
    torch.manual_seed(cfg.seed)
    env, learner = build(cfg)
    td = env.reset()
    learner.begin_episodes(env)
    features = env.transform  # f(s), observation and quasimetric inputs, as applied after every step
    chain = learner.deployment_policy()
    observed = features(td.clone())
    timed = {"deployment chain": lambda: chain(observed),
             "features + deployment chain": lambda: chain(features(td)),
             "features + torchrl actor": lambda: learner.policy(features(td))}
    rates = {name: [] for name in timed}
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(runs):
            for name, call in timed.items():
                for _ in range(20):
                    call()
                t0 = time.perf_counter()
                for _ in range(calls):
                    call()
                rates[name].append(calls / (time.perf_counter() - t0))
    env.close()
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--max-steps", type=int, default=200)
    parser.add_argument("--compare-envs", type=int, default=16, help="envs of the twin/PyBullet comparison (0: skip)")
    parser.add_argument("--inference-calls", type=int, default=2000)
    parser.add_argument("--inference-runs", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, 1-min load average {os.getloadavg()[0]:.1f}, "
          f"torch {torch.__version__}, 1 thread; {args.iterations} iterations x {args.num_envs} envs x "
          f"<= {args.max_steps} steps")
    bare = BareTwin(args.num_envs, args.max_steps)  # timed before every training iteration and after the last
    rate, shares = train_throughput("twin", args.num_envs, args.max_steps, args.iterations, between=bare.run)
    bare.run()
    twin = bare.rate()
    parts = ", ".join(f"{k.split('/')[1][:-2]} {100 * v:.0f}%" for k, v in shares.items())
    print(f"training loop (twin, {args.num_envs} envs): {rate:8.0f} frames/s  ({parts} of wall time)")
    print(f"bare twin + features ({args.num_envs} envs, random policy): {twin:8.0f} env-steps/s "
          f"(runs: {', '.join(f'{r:.0f}' for r in bare.rates)})")
    if args.compare_envs:
        compared = {backend: train_throughput(backend, args.compare_envs, args.max_steps, 1)[0]
                    for backend in ("twin", "pybullet")}
        print(f"training frames/s at {args.compare_envs} envs: twin {compared['twin']:.0f}, "
              f"PyBullet {compared['pybullet']:.0f}")
        print(f"train_frames_per_s_twin_over_pybullet: {compared['twin'] / compared['pybullet']:.2f}")
    rates = inference_rates(args.inference_calls, args.inference_runs)
    for name, runs in rates.items():
        print(f"{name} at batch 1, 1 thread: median {statistics.median(runs):.0f} Hz "
              f"(runs: {', '.join(f'{r:.0f}' for r in runs)})")
    print(f"inference_hz_batch1: {statistics.median(rates['deployment chain']):.0f}")
    print(f"train_over_twin_steps_ratio_{args.num_envs}: {rate / twin:.3f}")


if __name__ == "__main__":
    main()
