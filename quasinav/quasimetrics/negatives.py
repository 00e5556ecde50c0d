"""Random negative / goal indices within a flat batch."""

from __future__ import annotations

from typing import Literal

import torch


def negative_indices(
    batch: int, mode: Literal["roll", "shift"], device: torch.device | None = None
) -> torch.Tensor:
    """Index of another sample for each of ``batch`` samples (never the sample itself).

    ``"roll"`` pairs sample ``i`` with ``i + 1`` (QRL's rolled pairs, deterministic; a
    shuffled replay-buffer batch makes them random pairs); ``"shift"`` pairs it with
    ``i + k_i`` for a random ``k_i`` in ``[1, batch)`` (uses the torch RNG).

    Examples:
        >>> negative_indices(4, "roll")
        tensor([1, 2, 3, 0])
    """
    if batch < 2:
        raise ValueError(f"random pairs need a batch of at least 2 samples, got {batch}")
    if mode == "roll":
        shift = torch.ones(batch, dtype=torch.long, device=device)
    elif mode == "shift":
        shift = torch.randint(1, batch, (batch,), device=device)
    else:
        raise ValueError(f"negatives must be 'roll' or 'shift', got {mode!r}")
    return (torch.arange(batch, device=device) + shift) % batch
