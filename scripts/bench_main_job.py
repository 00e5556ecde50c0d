"""Wall time of the main job (``quasinav-demo``) against the code of an earlier commit, on this machine, in one run.

Both sides run the main job with their own defaults (and any ``--override``) into fresh folders, one after the other (``--repeats`` times,
alternating, baseline first), each timed from its process's start to its end. The baseline runs from a git
worktree of ``--baseline`` (its own package and ``conf/``, this checkout's Python environment); the worktree is
removed afterwards. The report gives every wall time, the median ratio and each side's held-out result, so a
speed-up that changed what the main job reaches shows beside it.

    python scripts/bench_main_job.py --baseline 9659b8b --report results/main_job_speed.md
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from quasinav.analysis.reports import machine_description, script_command, write_report

ROOT = Path(__file__).resolve().parents[1]
# where the main job's entry point lived: quasinav/cli/demo.py now, quasinav/demo.py before the cli/ package
DEMO_MODULES = ("quasinav.cli.demo", "quasinav.demo")


def git(*args: str) -> str:
    """``git <args>`` in this checkout: its output, or exit naming git's error."""
    done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"git {' '.join(args)} failed: {done.stderr.strip()}")
    return done.stdout.strip()


def demo_module(checkout: Path) -> str:
    """The main job's module in ``checkout``."""
    for module in DEMO_MODULES:
        if (checkout / (module.replace(".", "/") + ".py")).is_file():
            return module
    raise SystemExit(f"{checkout} has none of {', '.join(DEMO_MODULES)}: not a QuasiNav checkout with a main job")


def timed_main_job(checkout: Path, out: Path, overrides: list[str]) -> tuple[float, dict]:
    """Run the main job of ``checkout`` into ``out`` with Hydra ``overrides``: its wall time (s) and
    ``summary.json``."""
    env = dict(os.environ, PYTHONPATH=str(checkout), WANDB_MODE="disabled", MPLBACKEND="Agg")
    command = [sys.executable, "-m", demo_module(checkout), "--out", str(out),
               *(arg for override in overrides for arg in ("--override", override))]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=checkout, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"the main job of {checkout} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return seconds, json.loads((out / "summary.json").read_text())


def result_line(summary: dict) -> str:
    """The learned policy's held-out success and energy / grid-optimal (n/a: no episode reached the goal)."""
    learned = summary["learned"]
    ratio = learned["oracle_energy_ratio"]
    return (f"success {100 * learned['success_rate']:.0f}%, energy / grid-optimal "
            f"{'n/a' if ratio is None or ratio != ratio else f'{ratio:.3f}'}, {summary['frames']} training frames")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="the git revision to time against, e.g. 9659b8b")
    parser.add_argument("--repeats", type=int, default=1, help="main jobs per side (alternating)")
    parser.add_argument("--override", action="append", default=[],
                        help="a Hydra override for both sides' main jobs, e.g. iterations=4 (repeatable)")
    parser.add_argument("--report", type=Path, default=None, help="also write the results as markdown here")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    commit = git("rev-parse", "--verify", f"{args.baseline}^{{commit}}")
    load = os.getloadavg()[0]
    times, results = {"baseline": [], "current": []}, {}
    with tempfile.TemporaryDirectory() as tmp:
        worktree = Path(tmp) / "baseline"
        git("worktree", "add", "--detach", str(worktree), commit)
        try:
            for repeat in range(args.repeats):
                for side, checkout in (("baseline", worktree), ("current", ROOT)):
                    seconds, summary = timed_main_job(checkout, Path(tmp) / f"{side}-{repeat}", args.override)
                    times[side].append(seconds)
                    results[side] = result_line(summary)
                    print(f"{side} run {repeat + 1}: {seconds:.0f} s, {results[side]}", flush=True)
        finally:
            git("worktree", "remove", "--force", str(worktree))
    ratio = statistics.median(times["current"]) / statistics.median(times["baseline"])
    lines = ["# The main job's wall time against an earlier commit", "",
             f"- command: `{script_command(__file__, argv)}`",
             f"- machine: {machine_description()} (this script's; each main job sets its own, its config's `threads`); "
             f"load average {load:.2f} before the first run (shared: noisy)",
             f"- baseline: {commit[:12]}; current: this checkout at {git('rev-parse', '--short=12', 'HEAD')}"
             f"{' plus uncommitted changes' if git('status', '--porcelain', '--untracked-files=no') else ''}", "",
             "| code | wall time (s), each run | held-out result (last run) |", "|---|---|---|"]
    for side in times:
        lines.append(f"| {side} | {', '.join(f'{t:.0f}' for t in times[side])} | {results[side]} |")
    lines += ["", f"main_job_wall_ratio: {ratio:.3f}"]
    text = "\n".join(lines)
    if args.report:
        write_report(args.report, text)
    else:
        print(text)


if __name__ == "__main__":
    main()
