"""Comparisons of a learned distance table with the exact D* of a :class:`GridWorld`."""

from __future__ import annotations

import numpy as np
from scipy.stats import pearsonr

from quasinav.evaluation.episode_metrics import spearman
from quasinav.validation.gridworld.world import GridWorld


def potential_fit_r2(table: np.ndarray) -> float:
    """Share of the asymmetry ``A = T - T^T`` explained by a potential ``phi_i - phi_j``.

    1.0 means the asymmetry is exactly a potential difference (zero circulation: d_H can
    represent it); near 0 means rotational asymmetry. Pairs with an infinite entry are
    ignored (least-squares potential on the complete graph: ``phi = row means of A``).

    Examples:
        >>> potential_fit_r2(np.array([[0.0, 1.0], [3.0, 0.0]]))
        1.0
        >>> cycle = np.array([[0, 1, 2], [2, 0, 1], [1, 2, 0]], dtype=float)
        >>> round(potential_fit_r2(cycle), 6)
        0.0
    """
    finite = np.isfinite(table) & np.isfinite(table.T)
    a = np.where(finite, table - table.T, 0.0)
    total = (a**2).sum()
    if total == 0:
        return 1.0
    phi = a.sum(1) / np.maximum(finite.sum(1), 1)
    residual = np.where(finite, a - (phi[:, None] - phi[None, :]), 0.0)
    return float(1.0 - (residual**2).sum() / total)


def triangle_violation(table: np.ndarray) -> float:
    """Largest ``T[i, k] - (T[i, j] + T[j, k])`` over all triples (<= 0 for a quasimetric).

    Examples:
        >>> triangle_violation(np.array([[0.0, 1.0, 5.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]]))
        3.0
    """
    shortcut = np.full_like(table, np.inf)
    for j in range(table.shape[0]):
        np.minimum(shortcut, table[:, j, None] + table[None, j, :], out=shortcut)
    return float((table - shortcut).max())


def greedy_rollouts(
    world: GridWorld, table: np.ndarray, queries: np.ndarray, max_steps: int | None = None
) -> tuple[float, float]:
    """Greedy goal reaching: from ``s`` move to the neighbour ``n`` minimising ``c(s, n) + d(n, g)``.

    Returns the success rate and the mean ``path cost / D*`` over successful queries
    (``queries`` is an ``(Q, 2)`` array of ``(start, goal)`` with ``start != goal``).
    """
    d_star = world.shortest_paths()
    max_steps = max_steps or 4 * world.num_states
    csr = world.costs
    successes, ratios = 0, []
    for start, goal in queries:
        s, total = int(start), 0.0
        for _ in range(max_steps):
            if s == goal:
                break
            lo, hi = csr.indptr[s], csr.indptr[s + 1]
            nbrs, cost = csr.indices[lo:hi], csr.data[lo:hi]
            k = int(np.argmin(cost + table[nbrs, goal]))
            s, total = int(nbrs[k]), total + float(cost[k])
        if s == goal:
            successes += 1
            ratios.append(total / d_star[start, goal])
    return successes / len(queries), float(np.mean(ratios)) if ratios else float("nan")


def compare_with_ground_truth(
    world: GridWorld, table: np.ndarray, *, queries: int = 300, seed: int = 0
) -> dict[str, float]:
    """Spearman(d, D*), Spearman(d, steps), asymmetry correlation, scale, greedy reaching.

    ``asym_corr`` is Pearson's correlation of ``d - d^T`` with ``D* - D*^T`` over unordered
    pairs; ``d_over_dstar`` the median ratio; ``potential_r2`` the :func:`potential_fit_r2` of
    the learned table; ``triangle_violation`` that of :func:`triangle_violation`.
    """
    d_star, steps = world.shortest_paths(), world.step_counts()
    n = world.num_states
    off = ~np.eye(n, dtype=bool) & np.isfinite(d_star)
    upper = np.triu(np.ones((n, n), dtype=bool), 1) & np.isfinite(d_star) & np.isfinite(d_star.T)
    rng = np.random.default_rng(seed)
    starts, goals = np.nonzero(off)
    pick = rng.choice(len(starts), size=min(queries, len(starts)), replace=False)
    success, cost_ratio = greedy_rollouts(world, table, np.stack([starts[pick], goals[pick]], 1))
    return {
        "spearman": spearman(table[off], d_star[off]),
        "spearman_steps": spearman(table[off], steps[off]),
        "asym_corr": float(pearsonr((table - table.T)[upper], (d_star - d_star.T)[upper])[0]),
        "d_over_dstar": float(np.median(table[off] / d_star[off])),
        "potential_r2": potential_fit_r2(table),
        "triangle_violation": triangle_violation(table),
        "greedy_success": success,
        "greedy_cost_ratio": cost_ratio,
    }
