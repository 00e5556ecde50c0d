"""Top-down PNG of a terrain map with the robot's trajectory (matplotlib Agg, no pyplot, no global backend).

Example:
    >>> import numpy as np
    >>> from quasinav.terrain import make_scenario
    >>> sc = make_scenario("hill", seed=0, size=32)
    >>> trajectory_image(sc, np.array([[-3.0, 0.0], [0.0, 1.0], [3.0, 0.0]])).shape[-1]
    3

For a PyBullet camera view see :meth:`quasinav.envs.HuskyTerrainEnv.camera_image`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from quasinav.terrain import SOIL_NAMES, Scenario, TerrainMap

__all__ = ["plot_trajectory", "trajectory_image", "save_trajectory_png"]


def plot_trajectory(scenario: Scenario | TerrainMap, trajectory, *, start=None, goal=None, goal_radius=None,
                    title: str | None = None, size: float = 6.0) -> Figure:
    """A figure of the height map (shaded), soil-class boundaries, obstacles and ``trajectory (T, >=2)`` x, y.

    With a ``Scenario``, ``start``, ``goal`` and ``goal_radius`` default to the scenario's.
    """
    terrain = scenario.terrain if isinstance(scenario, Scenario) else scenario
    if isinstance(scenario, Scenario):
        start = scenario.start if start is None else start
        goal = scenario.goal if goal is None else goal
        goal_radius = scenario.goal_radius if goal_radius is None else goal_radius
    xy = np.asarray(trajectory, dtype=np.float64)
    xy = xy.reshape(-1, xy.shape[-1])[:, :2]
    x_min, x_max, y_min, y_max = terrain.extent
    fig = Figure(figsize=(size, size))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(terrain.heights.T, origin="lower", extent=(x_min, x_max, y_min, y_max), cmap="terrain")
    fig.colorbar(im, ax=ax, shrink=0.8, label="height (m)")
    if terrain.classes.min() != terrain.classes.max():
        xs, ys = terrain.xy_of(np.arange(terrain.shape[0]), np.arange(terrain.shape[1]))
        levels = np.arange(len(SOIL_NAMES) + 1) - 0.5
        ax.contour(xs, ys, terrain.classes.T.astype(float), levels=levels, colors="k", linewidths=0.5, alpha=0.5)
    for ox, oy, radius in terrain.obstacles:
        ax.add_patch(Circle((ox, oy), radius, color="0.25"))
    ax.plot(xy[:, 0], xy[:, 1], "-", color="magenta", lw=2.0, label="trajectory")
    if start is not None:
        ax.plot(*start, "o", color="tab:green", label="start")
    if goal is not None:
        ax.plot(*goal, "*", color="tab:red", ms=12, label="goal")
        if goal_radius:
            ax.add_patch(Circle(goal, goal_radius, fill=False, color="tab:red"))
    ax.set(xlabel="x (m)", ylabel="y (m)", xlim=(x_min, x_max), ylim=(y_min, y_max), aspect="equal")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def trajectory_image(scenario, trajectory, **kwargs) -> np.ndarray:
    """The figure of :func:`plot_trajectory` as an RGB ``(H, W, 3)`` uint8 array (e.g. for ``wandb.Image``)."""
    fig = plot_trajectory(scenario, trajectory, **kwargs)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def save_trajectory_png(path, scenario, trajectory, **kwargs) -> Path:
    """Write the figure of :func:`plot_trajectory` to ``path`` (PNG); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plot_trajectory(scenario, trajectory, **kwargs).savefig(path, dpi=100)
    return path
