"""Minibatches of a flat on-policy batch, shuffled by torch's global generator (seeded per iteration).

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> flat = TensorDict({"x": torch.arange(5)}, [5])
    >>> sorted(len(mb) for mb in minibatches(flat, 2))
    [1, 2, 2]
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from tensordict import TensorDictBase

__all__ = ["minibatches"]


def minibatches(flat: TensorDictBase, size: int) -> Iterator[TensorDictBase]:
    """One shuffled pass over ``flat`` in minibatches of ``size`` (the whole batch if it is smaller)."""
    size = min(size, flat.shape[0])
    perm = torch.randperm(flat.shape[0])
    for start in range(0, flat.shape[0], size):
        yield flat[perm[start:start + size]]
