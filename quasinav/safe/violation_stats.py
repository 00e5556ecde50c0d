"""Per-episode violation rates of a batch: the input of the constraint tighteners.

A batch with batch size ``[..., T]`` (time last, as collectors return it) is cut into episodes at
``done`` flags and at the end of each row; every piece, complete or not, counts as one episode.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> unsafe = torch.tensor([[1.0, 0.0, 0.0, 1.0]]).unsqueeze(-1)
    >>> done = torch.tensor([[False, True, False, False]]).unsqueeze(-1)
    >>> td = TensorDict({("next", "unsafe"): unsafe, ("next", "done"): done}, batch_size=[1, 4])
    >>> st = episode_violation_stats(td)
    >>> st.n_episodes, st.rate_mean, st.rates.tolist()
    (2, 0.5, [0.5, 0.5])
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

__all__ = ["ViolationStats", "episode_violation_stats"]


@dataclass(frozen=True)
class ViolationStats:
    """Per-episode rates ``rho_i = (1/T_i) sum_t unsafe_t`` and their summaries.

    ``rate_mean`` is step-weighted (all unsafe steps / all steps); ``rate_std`` is the sample
    standard deviation (ddof=1) of the per-episode rates, 0 with fewer than two episodes.
    """

    rates: torch.Tensor
    rate_mean: float
    rate_std: float
    n_episodes: int
    n_steps: int


def episode_violation_stats(
    batch: TensorDictBase,
    key: NestedKey = ("next", "unsafe"),
    done_key: NestedKey = ("next", "done"),
) -> ViolationStats:
    """Cut ``batch`` into episodes and return their violation rates (see module docstring)."""
    signal = batch.get(key).reshape(*batch.batch_size, -1)
    if signal.shape[-1] != 1:
        raise ValueError(f"{key!r} must have one value per step, got shape {tuple(signal.shape)}")
    signal = signal[..., 0].to(torch.float64)
    if (signal < 0).any() or not torch.isfinite(signal).all():
        raise ValueError(f"{key!r} must be finite and non-negative")
    ends = batch.get(done_key).reshape(*batch.batch_size, -1)[..., 0].clone().bool()
    ends[..., -1] = True
    signal, ends = signal.reshape(-1), ends.reshape(-1)
    episode = torch.cumsum(ends.long(), 0) - ends.long()
    n = int(ends.sum())
    counts = torch.zeros(n, dtype=torch.float64).index_add_(0, episode, torch.ones_like(signal))
    sums = torch.zeros(n, dtype=torch.float64).index_add_(0, episode, signal)
    rates = sums / counts
    std = float(rates.std(correction=1)) if n > 1 else 0.0
    return ViolationStats(
        rates=rates,
        rate_mean=float(sums.sum() / counts.sum()),
        rate_std=std,
        n_episodes=n,
        n_steps=int(counts.sum()),
    )
