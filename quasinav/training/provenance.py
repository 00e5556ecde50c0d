"""What produced a run: the code's git revision, the machine and the wall time, written next to its results.

``provenance.json`` in a run directory holds ``git_sha`` (``<sha>``, ``<sha>-dirty`` with uncommitted changes to
tracked files, or ``unknown`` outside a git checkout), ``started``/``finished`` (UTC, ISO 8601), ``wall_s`` (the
whole run: training and evaluation; summed over sessions when a run is resumed), ``host``, the library
versions, and the CPU (``cpu``: its model name; ``cpu_capability``: the vector instructions torch's kernels use).
A run repeats bit for bit only on the same code, library versions and CPU kind: the kernels' float results can
differ between CPUs (their vector instructions) and library versions, and training amplifies any difference
(``results/reproducibility.md``). ``quasinav-aggregate`` copies the revision and the CPU into ``runs.csv``.

Example:
    >>> import tempfile
    >>> with run_provenance(tempfile.mkdtemp()) as record:
    ...     pass
    >>> sorted(record) == sorted(["git_sha", "started", "finished", "wall_s", "host", "python", "torch", "numpy",
    ...                           "cpu", "cpu_capability"])
    True
"""

from __future__ import annotations

import contextlib
import datetime
import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

__all__ = ["git_revision", "cpu_model", "run_provenance", "PROVENANCE"]

PROVENANCE = "provenance.json"
_ROOT = Path(__file__).resolve().parents[2]


def git_revision(root: Path = _ROOT) -> str:
    """The checkout's commit, with ``-dirty`` if tracked files differ from it; ``unknown`` without git."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; ``platform.processor()`` where there is none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


@contextlib.contextmanager
def run_provenance(run_dir):
    """Write ``run_dir/provenance.json`` on entry and complete it on exit (also after an error); a resumed run
    adds this session's wall time to the recorded one and records the revision it resumed with."""
    path = Path(run_dir) / PROVENANCE
    previous = json.loads(path.read_text()) if path.is_file() else {}
    record = dict(git_sha=git_revision(), started=previous.get("started", _now()), finished=None,
                  wall_s=float(previous.get("wall_s", 0.0)), host=platform.node(),
                  python=platform.python_version(), torch=torch.__version__, numpy=np.__version__, cpu=cpu_model(),
                  cpu_capability=torch.backends.cpu.get_cpu_capability())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))
    start = time.perf_counter()
    try:
        yield record
    finally:
        record.update(finished=_now(), wall_s=record["wall_s"] + time.perf_counter() - start)
        path.write_text(json.dumps(record, indent=1))
