"""Wall time of the held-out PyBullet evaluation, serial (``eval.workers=1``) against ``eval.workers=2``.

The same episodes (``--episodes`` held-out hill episodes of ``--max-steps`` steps) are evaluated with the scripted
oracle pursuit policy by :func:`~quasinav.evaluation.held_out.evaluate_policy`, into fresh folders, serial and
parallel runs alternating ``--repeats`` times; the medians are reported, with a check that both gave the same
per-episode results. Every figure is measured in this run.

    python scripts/bench_eval.py --episodes 4 --max-steps 150 --repeats 3
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import torch

from quasinav.config.compose import compose_config
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.evaluation.held_out import evaluate_policy
from quasinav.evaluation.records import dumps
from quasinav.planning import oracle_plan


def follow_the_oracle(scenario) -> OraclePursuitPolicy:
    return OraclePursuitPolicy([oracle_plan(scenario.terrain, scenario.start, scenario.goal, scenario).waypoints])


def timed_eval(workers: int, args, out_dir: Path) -> tuple[float, str]:
    cfg = compose_config("train", ["eval.backend=pybullet", f"eval.episodes={args.episodes}",
                                   f"eval.max_steps={args.max_steps}", f"eval.workers={workers}"])
    start = time.perf_counter()
    record = evaluate_policy(cfg, follow_the_oracle, out_dir)
    return time.perf_counter() - start, dumps(record["per_episode"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-steps", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    times = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            rows = {}
            for workers in times:
                seconds, rows[workers] = timed_eval(workers, args, Path(tmp) / f"{repeat}-{workers}")
                times[workers].append(seconds)
            if rows[1] != rows[2]:
                raise SystemExit("serial and parallel evaluation gave different per-episode results")
    serial, parallel = statistics.median(times[1]), statistics.median(times[2])
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (shared: timings are noisy)")
    print(f"episodes: {args.episodes} held-out hill episodes in PyBullet, max_steps {args.max_steps}, oracle pursuit")
    print(f"serial_eval_s: {serial:.2f} (runs {', '.join(f'{t:.2f}' for t in times[1])})")
    print(f"parallel_eval_s_2_workers: {parallel:.2f} (runs {', '.join(f'{t:.2f}' for t in times[2])})")
    print("per-episode results identical: yes")
    print(f"parallel_eval_speedup_2_workers: {serial / parallel:.2f}")


if __name__ == "__main__":
    main()
