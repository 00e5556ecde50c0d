"""Tiny numpy/torch dispatch so one cost implementation serves the oracle (numpy) and the twin (torch)."""

from __future__ import annotations

import numpy as np
import torch


def xp(x):
    """The array namespace (``torch`` or ``numpy``) of ``x``."""
    return torch if isinstance(x, torch.Tensor) else np


def relu(x):
    """max(x, 0) elementwise."""
    return x.clamp(min=0) if isinstance(x, torch.Tensor) else np.maximum(x, 0)


def where(cond, a, b):
    """Elementwise ``a if cond else b``, in torch if any argument is a tensor; ``a`` and ``b`` may be Python
    scalars (two floats give torch's default dtype, two ints int64) and ``cond`` a Python bool."""
    if any(isinstance(x, torch.Tensor) for x in (cond, a, b)):
        return torch.where(torch.as_tensor(cond), a, b)
    return np.where(cond, a, b)


def check_finite(name: str, x) -> None:
    """Raise ValueError naming ``name`` if ``x`` holds NaN or inf."""
    bad = ~torch.isfinite(x).all() if isinstance(x, torch.Tensor) else not np.isfinite(x).all()
    if bad:
        raise ValueError(f"{name} contains NaN or inf")


def check_nonnegative(name: str, x) -> None:
    """Raise ValueError naming ``name`` if ``x`` holds NaN, inf or a negative value."""
    check_finite(name, x)
    if not isinstance(x, torch.Tensor):
        x = np.asarray(x)
    if (x < 0).any():
        raise ValueError(f"{name} must be >= 0, got a minimum of {float(x.min())}")
