"""Paired comparisons of two variants on the same held-out episodes.

Runs of one scenario and seed evaluate on the same terrains and start/goal pairs, so variant ``a`` and variant
``b`` are compared episode by episode (the pairing is checked: by default both runs' episodes must have the same
grid-optimal energies; :func:`same_straight_line` pairs an episode with its reverse, B -> A against A -> B). Per metric, the difference ``a - b`` is reported as

* the mean over seeds of each seed's mean episode difference, with a 95% Student-t interval over seeds, and
* a 95% two-level bootstrap interval: seeds resampled with replacement, then episodes within each drawn seed.

An episode enters a metric only where both sides have it (the energy ratio exists only for episodes that
reached the goal).

Example:
    >>> ep = lambda ratio, oracle: dict(success=1.0, oracle_energy_ratio=ratio, oracle_energy_J=oracle)
    >>> a = {0: [ep(1.0, 5.0), ep(1.1, 6.0)], 1: [ep(1.2, 7.0)]}
    >>> b = {0: [ep(1.5, 5.0), ep(1.3, 6.0)], 1: [ep(1.4, 7.0)]}
    >>> d = paired_difference(a, b, "oracle_energy_ratio")
    >>> round(d["mean"], 3), d["seeds"], d["episodes"]  # the mean of the seeds' means: (-0.35 - 0.2) / 2
    (-0.275, 2, 3)
"""

from __future__ import annotations

import math

import numpy as np

from quasinav.analysis.confidence import mean_ci

__all__ = ["PAIRED_METRICS", "episodes_by_seed", "seed_means", "paired_difference", "bootstrap_interval",
           "same_oracle_energy", "same_straight_line"]

# (per-episode key, label, scale of the difference)
PAIRED_METRICS = (
    ("success", "success (points)", 100.0),
    ("oracle_energy_ratio", "energy / grid-optimal (episodes both reached)", 1.0),
    ("energy_per_straight_m", "energy per straight-line m (J/m)", 1.0),
    ("violation_rate", "unsafe steps (points)", 100.0),
)


def episodes_by_seed(runs, select) -> dict[int, list[dict]]:
    """``{seed: per-episode records}`` of the runs for which ``select(run)`` holds; one run per seed."""
    out = {}
    for run in runs:
        if not select(run):
            continue
        seed = int(run["config"]["seed"])
        if seed in out:
            raise ValueError(f"two runs of seed {seed} match ({run['run_dir']}): keep one of them")
        out[seed] = run["per_episode"]
    return out


def _value(episode: dict, metric: str) -> float:
    value = episode.get(metric)
    return math.nan if value is None else float(value)


def seed_means(episodes: dict, metric: str, scale: float = 1.0) -> list[float]:
    """Each seed's mean of ``metric`` (times ``scale``) over the episodes that have it (NaN if none does)."""
    out = []
    for eps in episodes.values():
        v = np.array([_value(e, metric) for e in eps])
        out.append(scale * float(np.nanmean(v)) if np.isfinite(v).any() else math.nan)
    return out


def same_oracle_energy(x: dict, y: dict) -> bool:
    """Two episode records of the same terrain and start/goal pair: the same grid-optimal energy."""
    return math.isclose(_value(x, "oracle_energy_J"), _value(y, "oracle_energy_J"), rel_tol=1e-6)


def same_straight_line(x: dict, y: dict, tol_m: float = 0.5) -> bool:
    """Two episode records between the same two points, in either direction: the same straight-line distance from
    the robot's first pose to the goal (energy over energy per straight-line metre), within ``tol_m``."""
    straight = [_value(e, "energy_J") / _value(e, "energy_per_straight_m") for e in (x, y)]
    return abs(straight[0] - straight[1]) <= tol_m


def _differences(a: dict, b: dict, metric: str, scale: float, same_episode) -> dict[int, np.ndarray]:
    """Per common seed, the finite per-episode differences ``scale * (a - b)``, after checking the pairing."""
    out = {}
    for seed in sorted(set(a) & set(b)):
        ea, eb = a[seed], b[seed]
        if len(ea) != len(eb) or not all(same_episode(x, y) for x, y in zip(ea, eb)):
            raise ValueError(f"seed {seed}: the two variants' episodes are not the same terrains and start/goal "
                             f"pairs ({same_episode.__name__} fails)")
        d = scale * (np.array([_value(x, metric) for x in ea]) - np.array([_value(y, metric) for y in eb]))
        d = d[np.isfinite(d)]
        if d.size:
            out[seed] = d
    return out


def bootstrap_interval(per_seed: dict[int, np.ndarray], *, draws: int = 4000, seed: int = 0,
                       confidence: float = 0.95) -> tuple[float, float]:
    """Percentile interval of the mean of seed means under resampling seeds, then episodes within each seed.

    >>> lo, hi = bootstrap_interval({0: np.array([1.0, 1.0]), 1: np.array([1.0])})
    >>> lo == hi == 1.0
    True
    """
    if not per_seed:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    groups = list(per_seed.values())
    stats = np.empty(draws)
    for i in range(draws):
        picked = rng.integers(len(groups), size=len(groups))
        stats[i] = np.mean([rng.choice(groups[k], size=groups[k].size).mean() for k in picked])
    tail = 50 * (1 - confidence)
    lo, hi = np.percentile(stats, [tail, 100 - tail])
    return float(lo), float(hi)


def paired_difference(a: dict, b: dict, metric: str, scale: float = 1.0, same_episode=same_oracle_energy) -> dict:
    """``a - b`` in ``metric`` (times ``scale``) over the seeds both have, ``a``/``b`` as :func:`episodes_by_seed`
    gives them: ``mean`` (of seed means), ``half`` (t half-width over seeds), ``boot_lo``/``boot_hi``,
    ``seeds`` and ``episodes`` (the pairs used). ``same_episode(x, y)`` checks that each pair of episode records
    is one episode (:func:`same_oracle_energy`, or :func:`same_straight_line` for a pair and its reverse)."""
    per_seed = _differences(a, b, metric, scale, same_episode)
    mean, half, n = mean_ci([d.mean() for d in per_seed.values()])
    lo, hi = bootstrap_interval(per_seed)
    return dict(mean=mean, half=half, boot_lo=lo, boot_hi=hi, seeds=n,
                episodes=int(sum(d.size for d in per_seed.values())))
