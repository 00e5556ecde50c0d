"""quasinav-demo, the main job: a short QuasiNav training on the hill scenario (conf/experiment/demo.yaml),
then a held-out evaluation in PyBullet of the learned policy and of a uniformly random policy on the very
same terrains and start/goal pairs; prints both metric tables and saves the trajectory figure. The random
policy's episodes run in a forked process on the core that the (one-thread) training leaves free.

    quasinav-demo --out results/demo            # 2-3 minutes on 2 cores (112 s and 174 s on two VMs)
    quasinav-demo --override iterations=4       # any Hydra override of the training config
    quasinav-demo --report results/main_job.md  # also write the table, command and machine as markdown
"""

from __future__ import annotations

import copy
import logging
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import torch

from quasinav.agent.algorithms.random_policy import UniformActor
from quasinav.cli.arguments import parser_for
from quasinav.config.compose import compose_config
from quasinav.config.schema import option
from quasinav.costs import RobotConstants
from quasinav.envs import EnvSettings
from quasinav.evaluation.held_out import evaluate_policy
from quasinav.evaluation.worker_pool import BackgroundJob, available_cores
from quasinav.evaluation.records import write_json
from quasinav.analysis.reports import machine_description, write_report
from quasinav.training.loop import run

log = logging.getLogger("quasinav")

RANDOM_POLICY_ID = "random-uniform"

ROWS = [
    ("success_rate", "success (goal reached within the safety limit)", 100.0, "%"),
    ("reach_rate", "goal reached", 100.0, "%"),
    ("energy_J", "energy", 1.0, "J"),
    ("energy_per_straight_m", "energy per straight-line metre", 1.0, "J/m"),
    ("energy_per_progress_m", "energy per metre of progress to the goal", 1.0, "J/m"),
    ("oracle_energy_ratio", "energy / grid-optimal (reached episodes)", 1.0, ""),
    ("violation_rate", "safety violations (share of steps)", 100.0, "%"),
    ("violation_episodes", "episodes with a violation", 100.0, "%"),
    ("uphill_energy_share", "uphill share of energy (oracle in brackets)", 1.0, ""),
]


def random_policy_for(scenario) -> UniformActor:
    """The uniform random (v, omega) policy of ``algo=random`` over the env's action bounds, for one env."""
    robot, settings = RobotConstants(), EnvSettings()
    return UniformActor("observation", torch.tensor([settings.v_min, -robot.omega_max]),
                        torch.tensor([robot.v_max, robot.omega_max]))


def start_random_episodes(cfg, out_dir) -> BackgroundJob | None:
    """Record the random policy's held-out episodes in ``out_dir`` from a forked process with one worker, beside
    the training (which uses ``cfg.threads`` cores); ``None`` where the machine has no core to spare."""
    if available_cores() <= cfg.threads:
        return None
    one_worker = copy.deepcopy(cfg)
    one_worker.eval.workers = 1  # a forked job runs its episodes in-process: it cannot start workers
    return BackgroundJob(lambda _: evaluate_policy(one_worker, random_policy_for, out_dir, policy_id=RANDOM_POLICY_ID),
                         "random policy evaluation")


def evaluate_random(cfg, out_dir, started: BackgroundJob | None) -> dict:
    """The random policy's evaluation record: the episodes ``started`` recorded, and any it did not."""
    failure = started.wait() if started is not None else None
    if failure:
        log.warning("the random policy's background evaluation failed (%s): running its missing episodes here",
                    failure)
    return evaluate_policy(cfg, random_policy_for, out_dir, policy_id=RANDOM_POLICY_ID)


def format_table(learned: dict, random: dict) -> str:
    lines = [f"{'metric':<46} {'QuasiNav':>12} {'random':>12}", "-" * 72]
    for key, title, scale, unit in ROWS:
        cells = []
        for record in (learned, random):
            value = record["metrics"].get(key, float("nan")) * scale
            if value != value:
                cells.append("n/a")
            else:
                cells.append(f"{value:.1f}{unit}" if unit else f"{value:.3f}")
        if key == "uphill_energy_share":
            cells = [f"{c} ({learned['metrics']['oracle_uphill_energy_share']:.3f})" for c in cells]
        lines.append(f"{title:<46} {cells[0]:>12} {cells[1]:>12}")
    lines.append("n/a: no episode reached the goal (ratio) or got any closer to it (energy per metre of progress)")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = parser_for("quasinav-demo", __doc__)
    parser.add_argument("--out", type=Path, default=Path("results/demo"),
                        help="folder for the training run (run/), the random policy's evaluation (random/) and "
                        "summary.json")
    parser.add_argument("--override", action="append", default=[],
                        help="a Hydra override of the training config, e.g. iterations=4 (repeatable)")
    parser.add_argument("--report", type=Path, default=None, help="also write the results as markdown here")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    cfg = compose_config("train", ["experiment=demo", *args.override])
    started = start_random_episodes(cfg, args.out / "random")
    result = run(cfg, args.out / "run")
    random = evaluate_random(cfg, args.out / "random", started)
    learned = result["eval"]
    heading = (f"{option(cfg.scenario.name)} scenario, {learned['episodes']} held-out episodes in "
               f"{learned['backend']}, after {result['frames']} training frames ({result['iterations']} iterations, "
               f"{cfg.env.backend.name}, seed {cfg.seed}; ablation {cfg.ablation}: route margin "
               f"{cfg.algo.route_margin_deg:g} deg, cost limit {100 * cfg.algo.cost_limit:g}% of steps):")
    print(f"\n{heading}\n{format_table(learned, random)}\n\ntrajectory figure: {learned['figure']}")
    if args.report:
        command = shlex.join(["quasinav-demo", *(argv if argv is not None else sys.argv[1:])])
        write_report(args.report, [
            "# The main job", "", f"- command: `{command}`",
            f"- date: {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, wall time {time.perf_counter() - start:.0f} s",
            f"- machine: {machine_description()}", "", heading, "", "```", format_table(learned, random), "```"])
    write_json(args.out / "summary.json", dict(learned=learned["metrics"], random=random["metrics"],
                                               frames=result["frames"]))


if __name__ == "__main__":
    main()
