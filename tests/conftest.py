"""Shared test settings: no network logging, deterministic single-threaded torch."""

import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
os.environ.setdefault("MPLBACKEND", "Agg")
torch.set_num_threads(1)


@pytest.fixture
def level_energy_per_metre():
    """J per metre of level driving at the oracle's nominal 0.8 m/s on soil ``crr``, written out from the model's
    constants (reference/terrain.md 4.3): (P_base + k_v v^2) / v + m g Crr / eta."""
    return lambda crr: (60.0 + 5.0 * 0.8**2) / 0.8 + 50.0 * 9.81 * crr / 0.75
