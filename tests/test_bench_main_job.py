"""scripts/bench_main_job.py: the main job timed against an earlier commit's."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from test_demo import TINY

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "bench_main_job.py"


def _bench(*args, timeout=600):
    env = dict(os.environ, PYTHONPATH=str(ROOT), WANDB_MODE="disabled")
    return subprocess.run([sys.executable, str(SCRIPT), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_an_unknown_baseline_is_refused_by_name():
    done = _bench("--baseline", "no-such-revision", timeout=60)
    assert done.returncode != 0 and "no-such-revision" in done.stderr


@pytest.mark.slow  # two tiny main jobs in fresh processes (~35 s)
def test_timing_against_this_commit_reports_both_sides_and_ends_with_the_ratio(tmp_path):
    report = tmp_path / "speed.md"
    done = _bench("--baseline", "HEAD", "--report", str(report), *(a for o in TINY for a in ("--override", o)))
    assert done.returncode == 0, done.stderr[-3000:]
    last = done.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"main_job_wall_ratio: \d+\.\d{3}", last) and float(last.split()[1]) > 0
    text = report.read_text()
    rows = re.findall(r"^\| (baseline|current) \| (\d+) \| success \d+%, energy / grid-optimal (\S+), (\d+) training",
                      text, flags=re.M)
    assert [row[0] for row in rows] == ["baseline", "current"]
    assert rows[0][2:] == rows[1][2:]  # the same code: the same held-out result and frames
    worktrees = subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True, text=True).stdout
    assert "/baseline " not in worktrees  # the script removed its worktree

