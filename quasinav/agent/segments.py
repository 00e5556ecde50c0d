"""Short driven segments of ``[N, T]`` rollouts: for each step ``t``, the state ``k`` steps later and the step
costs summed over ``t .. t + k - 1``, with ``k`` uniform in ``1 .. max_segment`` and cut at the end of ``t``'s
episode. The segment loss (:class:`~quasinav.objectives.SegmentCostLoss`) and the cost loss's multi-step
constraint read them as ``("future", ...)``; the offline route check
(:func:`quasinav.validation.route_quality.training_batch`) and the online quasimetric update
(:class:`~quasinav.agent.learner.Learner`) both build them here.

Example:
    >>> import torch
    >>> nxt = torch.arange(6.0).view(1, 6, 1)  # the state after step t is t
    >>> episode = torch.tensor([[0, 0, 0, 1, 1, 1]])
    >>> seg = future_segments(nxt, {"energy": torch.ones(1, 6)}, episode, max_segment=2,
    ...                       generator=torch.Generator().manual_seed(0))
    >>> bool((seg["energy"].squeeze(-1) == seg["steps"]).all())  # one unit of energy per step
    True
    >>> bool((seg["qm_state"][0, 2] == 2.0).all())  # step 2 ends its episode: its segment is that one step
    True
"""

from __future__ import annotations

import torch

__all__ = ["future_segments", "episode_ids"]


def episode_ids(done: torch.Tensor) -> torch.Tensor:
    """``[N, T]`` episode index of each step of rollouts whose ``done`` ``[N, T]`` ends an episode at a step."""
    n = done.shape[0]
    return torch.cumsum(torch.cat([torch.zeros(n, 1, dtype=torch.long), done[:, :-1].long()], 1), 1)


def future_segments(next_state: torch.Tensor, step_costs: dict[str, torch.Tensor], episode: torch.Tensor, *,
                    max_segment: int, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    """The segment of every step of ``[N, T]`` rollouts.

    Args:
        next_state: ``[N, T, D]``, the state after each step.
        step_costs: ``[N, T]`` per-step costs by name, each summed over the segment.
        episode: ``[N, T]`` episode ids (:func:`episode_ids`; a segment never crosses into the next id).
        max_segment: the longest segment in steps (>= 1).
        generator: draws the lengths (torch's global generator if ``None``).

    Returns:
        ``qm_state`` ``[N, T, D]`` (the state at the segment's end), ``steps`` ``[N, T]`` (its length ``k``) and
        each cost ``[N, T, 1]``.
    """
    if max_segment < 1:
        raise ValueError(f"max_segment must be >= 1, got {max_segment}")
    n, t = episode.shape
    steps = torch.arange(t).expand(n, t)
    k = torch.randint(1, max_segment + 1, (n, t), generator=generator)
    last = (steps + k - 1).clamp(max=t - 1)  # the segment's last step; shortened to stay in its episode
    while (cut := episode.gather(1, last) != episode).any():
        last = torch.where(cut, last - 1, last)
    index = last.view(n, t, *([1] * (next_state.dim() - 2))).expand_as(next_state)
    out = {"qm_state": next_state.gather(1, index), "steps": last - steps + 1}
    for key, step in step_costs.items():
        step = step.reshape(n, t)
        total = torch.cumsum(step, 1)
        out[key] = (total.gather(1, last) - total + step)[..., None]
    return out
