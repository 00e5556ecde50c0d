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
    """Elementwise ``a if cond else b``; ``a`` and ``b`` may be Python scalars."""
    if isinstance(cond, torch.Tensor):
        return torch.where(cond, torch.as_tensor(a, dtype=torch.get_default_dtype(), device=cond.device),
                           torch.as_tensor(b, dtype=torch.get_default_dtype(), device=cond.device))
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
