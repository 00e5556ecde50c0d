"""Top-down figures of a scenario: shaded elevation, soil classes, unsafe cells and routes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LightSource, ListedColormap  # noqa: E402

from quasinav.terrain.soils import SOIL_NAMES  # noqa: E402

__all__ = ["draw_scenario", "save_scenario_figure"]

SOIL_COLOURS = ["#6b6b6b", "#b59b6a", "#5f9e4d", "#e3cf8a", "#6b4a2f"]


def draw_scenario(ax, scenario, routes: dict | None = None, show_classes: bool = True):
    """Draw ``scenario`` on ``ax``; ``routes`` maps a label to an (N, 2) array of waypoints in metres."""
    t = scenario.terrain
    x0, x1, y0, y1 = t.extent
    extent = (x0, x1, y0, y1)
    shade = LightSource(azdeg=315, altdeg=45).hillshade(t.heights.T, dx=t.resolution, dy=t.resolution)
    if show_classes:
        ax.imshow(t.classes.T, origin="lower", extent=extent, cmap=ListedColormap(SOIL_COLOURS),
                  vmin=-0.5, vmax=len(SOIL_NAMES) - 0.5, interpolation="nearest")
        ax.imshow(shade, origin="lower", extent=extent, cmap="gray", alpha=0.45)
    else:
        ax.imshow(t.heights.T, origin="lower", extent=extent, cmap="terrain")
    ax.contour(*np.meshgrid(np.linspace(x0, x1, t.shape[0]), np.linspace(y0, y1, t.shape[1]), indexing="ij"),
               t.heights, levels=10, colors="k", linewidths=0.3, alpha=0.5)
    unsafe = np.ma.masked_where(~(t.slope > scenario.safety.unsafe_slope), np.ones(t.shape))
    ax.imshow(unsafe.T, origin="lower", extent=extent, cmap=ListedColormap(["#d62728"]), alpha=0.55)
    for ox, oy, r in t.obstacles:
        ax.add_patch(plt.Circle((ox, oy), r, color="k"))
    if scenario.grain is not None:
        step = max(1, t.shape[0] // 16)
        gx, gy = t.xy_of(np.arange(0, t.shape[0], step), np.arange(0, t.shape[1], step))
        g = scenario.grain[::step, ::step]
        ax.quiver(*np.meshgrid(gx, gy, indexing="ij"), np.cos(g), np.sin(g), color="w", alpha=0.7, width=0.003)
    for (label, waypoints), colour in zip((routes or {}).items(), ["#1f77b4", "#ff7f0e", "#9467bd", "#17becf"]):
        w = np.asarray(waypoints)
        ax.plot(w[:, 0], w[:, 1], color=colour, lw=2, label=label)
    ax.plot(*scenario.start, "o", color="w", mec="k", ms=8)
    ax.plot(*scenario.goal, "*", color="gold", mec="k", ms=14)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario.name} (seed {scenario.seed})")
    if routes:
        ax.legend(loc="lower left", fontsize=7)
    return ax


def save_scenario_figure(scenario, path, routes: dict | None = None) -> Path:
    """Render ``scenario`` with ``routes`` to a PNG at ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=110)
    draw_scenario(ax, scenario, routes)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in SOIL_COLOURS] + [plt.Rectangle((0, 0), 1, 1, color="#d62728")]
    fig.legend(handles, list(SOIL_NAMES) + ["unsafe > 25 deg"], loc="upper center", ncol=6, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path)
    plt.close(fig)
    return path
