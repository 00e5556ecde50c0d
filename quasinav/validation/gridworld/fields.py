"""Asymmetric-cost grid worlds with known structure (the fields of ``results/quasimetric_validation.md``).

* ``slope``: Gaussian hill plus a tilt, ``c = 1 + 2 relu(dh) + 0.3 relu(-dh)``;
  conservative asymmetry (a potential difference), costs close to step counts.
* ``mud``: a mud band (7 per step inside) and a steep hill, ``c = 1 + 3 (mud_i + mud_j) + 6 relu(dh) + 0.3 relu(-dh)``;
  conservative, but costs and step counts disagree.
* ``vortex``: ``c = 1 + 1.5 relu(-cos(move, counter-clockwise tangent))``; rotational,
  non-zero circulation.
* ``one_way``: a drop-off down the middle, cheap to descend, climbable only on two ramps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from quasinav.validation.gridworld.world import GridWorld

_MOVES = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])


def _lattice(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell positions and the 4-connected directed edges of a ``size x size`` grid."""
    if size < 3:
        raise ValueError(f"size must be at least 3, got {size}")
    xy = np.stack(np.meshgrid(np.arange(size), np.arange(size), indexing="ij"), -1).reshape(-1, 2)
    index = {tuple(p): i for i, p in enumerate(xy)}
    src, dst = [], []
    for i, p in enumerate(xy):
        for m in _MOVES:
            j = index.get((p[0] + m[0], p[1] + m[1]))
            if j is not None:
                src.append(i)
                dst.append(j)
    return xy.astype(np.float64), np.array(src), np.array(dst)


def _slope_costs(h: np.ndarray, src, dst, up: float, down: float) -> np.ndarray:
    dh = h[dst] - h[src]
    return up * np.maximum(dh, 0.0) + down * np.maximum(-dh, 0.0)


def slope_field(size: int = 10) -> GridWorld:
    xy, src, dst = _lattice(size)
    c = (size - 1) / 2
    h = 3.0 * np.exp(-((xy - c) ** 2).sum(-1) / (2 * (size / 5) ** 2)) + 0.2 * xy[:, 0]
    return GridWorld.from_edges("slope", xy, src, dst, 1.0 + _slope_costs(h, src, dst, 2.0, 0.3))


def mud_field(size: int = 10) -> GridWorld:
    xy, src, dst = _lattice(size)
    h = 3.0 * np.exp(-((xy - [0.7 * size, 0.3 * size]) ** 2).sum(-1) / (2 * (size / 4) ** 2))
    mud = ((xy[:, 1] >= 0.3 * size) & (xy[:, 1] < 0.7 * size) & (xy[:, 0] < 0.7 * size)).astype(float)
    cost = 1.0 + 3.0 * (mud[src] + mud[dst]) + _slope_costs(h, src, dst, 6.0, 0.3)
    return GridWorld.from_edges("mud", xy, src, dst, cost)


def vortex_field(size: int = 10) -> GridWorld:
    xy, src, dst = _lattice(size)
    mid = 0.5 * (xy[src] + xy[dst]) - (size - 1) / 2
    tangent = np.stack([-mid[:, 1], mid[:, 0]], -1)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=-1, keepdims=True), 1e-9)
    alignment = ((xy[dst] - xy[src]) * tangent).sum(-1)
    return GridWorld.from_edges("vortex", xy, src, dst, 1.0 + 1.5 * np.maximum(-alignment, 0.0))


def one_way_field(size: int = 10) -> GridWorld:
    xy, src, dst = _lattice(size)
    wall = size // 2
    climb = (xy[src, 0] == wall) & (xy[dst, 0] == wall - 1)
    ramp = (xy[src, 1] == 0) | (xy[src, 1] == size - 1)
    keep = ~climb | ramp
    drop = (xy[src, 0] == wall - 1) & (xy[dst, 0] == wall)
    cost = np.where(drop, 0.5, np.where(climb, 4.0, 1.0))
    return GridWorld.from_edges("one_way", xy, src[keep], dst[keep], cost[keep])


FIELDS: dict[str, Callable[[int], GridWorld]] = {
    "slope": slope_field,
    "mud": mud_field,
    "vortex": vortex_field,
    "one_way": one_way_field,
}
