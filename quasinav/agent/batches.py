"""Minibatches of a flat on-policy batch, shuffled by torch's global generator (seeded per iteration).

Each pass draws one permutation, gathers the batch in that order once and yields consecutive slices of it (views):
the minibatch ``k`` is ``flat[perm[k * size:(k + 1) * size]]``, without one gather per minibatch.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> flat = TensorDict({"x": torch.arange(5)}, [5])
    >>> sorted(len(mb) for mb in minibatches(flat, 2))
    [1, 2, 2]
    >>> _ = torch.manual_seed(0); got = torch.cat([mb["x"] for mb in minibatches(flat, 2)])
    >>> _ = torch.manual_seed(0); torch.equal(got, torch.randperm(5))
    True
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from tensordict import TensorDictBase

__all__ = ["minibatches"]


def minibatches(flat: TensorDictBase, size: int) -> Iterator[TensorDictBase]:
    """One shuffled pass over ``flat`` in minibatches of ``size`` (the whole batch if it is smaller)."""
    n = flat.shape[0]
    if n < 1 or size < 1:
        raise ValueError(f"need a batch of >= 1 samples and a minibatch size >= 1, got {n} samples, size {size}")
    size = min(size, n)
    shuffled = flat[torch.randperm(n)]
    for start in range(0, n, size):
        yield shuffled[start:start + size]
