"""Shared test settings: no network logging, deterministic single-threaded torch; running a CLI."""

import os
import subprocess
import sys

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
os.environ.setdefault("MPLBACKEND", "Agg")
torch.set_num_threads(1)


@pytest.fixture
def level_energy_per_metre():
    """J per metre of level driving at the oracle's nominal 0.8 m/s on soil ``crr``, written out from the model's
    constants (quasinav.costs.constants): (P_base + k_v v^2) / v + m g Crr / eta."""
    return lambda crr: (60.0 + 5.0 * 0.8**2) / 0.8 + 50.0 * 9.81 * crr / 0.75


def _run_cli(args, cwd, *, ok=True, **env):
    """``python -m <args>`` in ``cwd`` as a user would run it; asserts it succeeded (or, ``ok=False``, failed)."""
    environment = {**os.environ, "WANDB_MODE": "disabled", **env}
    proc = subprocess.run([sys.executable, "-m", *args], cwd=cwd, env=environment, capture_output=True, text=True,
                          timeout=900)
    assert (proc.returncode == 0) == ok, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


@pytest.fixture
def run_cli():
    """The CLI runner: ``run_cli(["quasinav.cli.train", "experiment=smoke"], cwd)``."""
    return _run_cli
