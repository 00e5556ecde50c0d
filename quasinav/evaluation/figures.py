"""Every figure of the project: the top-down scenario map with routes and trajectories, and the results plots
(learning curves, ablation bars) that ``quasinav-aggregate`` writes.

Figures are built on matplotlib's object API (``Figure`` + Agg canvas, no pyplot state), so they are safe in
worker processes and never touch a global backend. One palette serves every map: soil classes, unsafe
cells, obstacles and the directional grain each get a legend entry.

Example:
    >>> import numpy as np
    >>> from quasinav.terrain import make_scenario
    >>> sc = make_scenario("hill", seed=0, size=32)
    >>> figure_image(scenario_figure(sc, {"path": np.array([[-3.0, 0.0], [3.0, 0.0]])})).shape[-1]
    3
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LightSource, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from quasinav.terrain.soils import SOIL_NAMES

__all__ = ["SOIL_COLOURS", "ROUTE_COLOURS", "draw_scenario", "scenario_figure", "figure_image", "save_figure",
           "save_scenario_figure", "trajectories_figure", "energy_breakdown_figure",
           "learning_curves_figure", "bars_figure", "violation_figure"]

SOIL_COLOURS = ["#6b6b6b", "#b59b6a", "#5f9e4d", "#e3cf8a", "#6b4a2f"]
UNSAFE_COLOUR = "#d62728"
# routes keep their colour by position: the first (the policy / trajectory) is always blue, the second orange
ROUTE_COLOURS = ["#1f77b4", "#ff7f0e", "#9467bd", "#17becf", "#e377c2", "#8c564b", "#bcbd22", "#7f7f7f",
                 "#2ca02c", "#aec7e8", "#ff9896", "#c5b0d5"]


def _new_figure(size: tuple[float, float], dpi: int = 110) -> Figure:
    fig = Figure(figsize=size, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def draw_scenario(ax, scenario, routes: dict | None = None, title: str | None = None) -> list:
    """Draw ``scenario`` (soil classes over a hill-shade, contours, unsafe cells, obstacles, the grain arrows
    where the scenario has one, start and goal) and ``routes`` (label -> (N, 2) waypoints in metres) on
    ``ax``. Returns the legend handles of the map's layers."""
    t = scenario.terrain
    extent = tuple(t.extent)
    x0, x1, y0, y1 = extent
    shade = LightSource(azdeg=315, altdeg=45).hillshade(t.heights.T, dx=t.resolution, dy=t.resolution)
    ax.imshow(t.classes.T, origin="lower", extent=extent, cmap=ListedColormap(SOIL_COLOURS),
              vmin=-0.5, vmax=len(SOIL_NAMES) - 0.5, interpolation="nearest")
    ax.imshow(shade, origin="lower", extent=extent, cmap="gray", alpha=0.45)
    ax.contour(*np.meshgrid(np.linspace(x0, x1, t.shape[0]), np.linspace(y0, y1, t.shape[1]), indexing="ij"),
               t.heights, levels=10, colors="k", linewidths=0.3, alpha=0.5)
    unsafe = np.ma.masked_where(~(t.slope > scenario.safety.unsafe_slope), np.ones(t.shape))
    ax.imshow(unsafe.T, origin="lower", extent=extent, cmap=ListedColormap([UNSAFE_COLOUR]), alpha=0.55)
    present = sorted(set(np.unique(t.classes).tolist()))
    handles = [Patch(color=SOIL_COLOURS[k], label=SOIL_NAMES[k]) for k in present]
    handles.append(Patch(color=UNSAFE_COLOUR, alpha=0.55,
                         label=f"unsafe > {np.degrees(scenario.safety.unsafe_slope):.0f} deg"))
    for ox, oy, r in t.obstacles:
        ax.add_patch(Circle((ox, oy), r, color="k"))
    if len(t.obstacles):
        handles.append(Line2D([], [], ls="", marker="o", color="k", label="obstacle"))
    if scenario.grain is not None:
        step = max(1, t.shape[0] // 16)
        gx, gy = t.xy_of(np.arange(0, t.shape[0], step), np.arange(0, t.shape[1], step))
        g = scenario.grain[::step, ::step]
        ax.quiver(*np.meshgrid(gx, gy, indexing="ij"), np.cos(g), np.sin(g), color="w", alpha=0.7, width=0.003)
        handles.append(Line2D([], [], ls="", marker=r"$\rightarrow$", ms=10, color="w", mec="k",
                              label="grain (cheap direction)"))
    for (label, waypoints), colour in zip((routes or {}).items(), ROUTE_COLOURS):
        w = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        ax.plot(w[:, 0], w[:, 1], color=colour, lw=2, label=label)
    ax.plot(*scenario.start, "o", color="w", mec="k", ms=8, label="start")
    ax.plot(*scenario.goal, "*", color="gold", mec="k", ms=14, label="goal")
    ax.set(xlabel="x (m)", ylabel="y (m)", xlim=(x0, x1), ylim=(y0, y1), aspect="equal")
    ax.set_title(title or f"{scenario.name} (seed {scenario.seed})", fontsize=9)
    ax.legend(loc="lower left", fontsize=7)
    return handles


def scenario_figure(scenario, routes: dict | None = None, title: str | None = None) -> Figure:
    """A one-panel figure of :func:`draw_scenario` with the map's legend above it."""
    fig = _new_figure((6.4, 6.4))
    ax = fig.add_subplot()
    handles = draw_scenario(ax, scenario, routes, title)
    fig.legend(handles=handles, loc="upper center", ncol=min(len(handles), 4), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return fig


def trajectories_figure(panels: dict[str, tuple[object, dict, tuple | None]]) -> Figure:
    """The paper's Fig. 4 layout: one map panel per key of ``panels`` (a scenario), each ``(scenario, routes,
    reference)``: the map and ``routes`` (label -> (N, 2) trajectory) drawn by :func:`draw_scenario`, and
    ``reference`` (``(label, waypoints)`` or ``None``, e.g. the grid-optimal route) in black dashes over them."""
    fig = _new_figure((6.0 * max(len(panels), 1), 6.8))
    for k, (title, (scenario, routes, reference)) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1)
        if len(routes) > len(ROUTE_COLOURS):
            raise ValueError(f"{title}: {len(routes)} routes, but only {len(ROUTE_COLOURS)} route colours")
        handles = draw_scenario(ax, scenario, routes, title)
        if reference is not None:
            w = np.asarray(reference[1], dtype=np.float64).reshape(-1, 2)
            ax.plot(w[:, 0], w[:, 1], color="k", ls="--", lw=1.6, label=reference[0])
        routes_legend = ax.legend(loc="lower left", fontsize=6)
        ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.04), ncol=3, fontsize=6, frameon=False)
        ax.add_artist(routes_legend)  # the routes' legend in the panel, the map's above it
    fig.tight_layout()
    return fig


def energy_breakdown_figure(panels: dict[str, dict[str, dict[str, float]]]) -> Figure:
    """One panel per key of ``panels`` (a scenario), each a dict label -> {term: energy}, in units of the
    grid-optimal route's energy: one stacked horizontal bar per label, the optimum's total (1) dashed."""
    fig = _new_figure((6.4 * max(len(panels), 1), 1.5 + 0.42 * max(len(b) for b in panels.values())))
    for k, (name, bars) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1)
        terms = list(dict.fromkeys(t for b in bars.values() for t in b))
        left = np.zeros(len(bars))
        for term, colour in zip(terms, ROUTE_COLOURS):
            widths = np.array([b.get(term, 0.0) for b in bars.values()])
            ax.barh(range(len(bars)), widths, left=left, color=colour, label=term)
            left += widths
        ax.axvline(1.0, color="k", ls="--", lw=0.8)
        ax.set_yticks(range(len(bars)), list(bars), fontsize=7)
        ax.invert_yaxis()
        ax.set(title=name, xlabel="energy / grid-optimal route's (episodes reached)")
        ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.08), ncol=len(terms), frameon=False)
    fig.tight_layout()
    return fig


def figure_image(fig: Figure) -> np.ndarray:
    """``fig`` as an RGB ``(H, W, 3)`` uint8 array (e.g. for ``wandb.Image``)."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def save_figure(fig: Figure, path) -> Path:
    """Write ``fig`` to ``path`` (PNG), creating its folder; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def save_scenario_figure(scenario, path, routes: dict | None = None, title: str | None = None) -> Path:
    """:func:`scenario_figure` written to ``path``; returns the path."""
    return save_figure(scenario_figure(scenario, routes, title), path)


def learning_curves_figure(panels: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]], ylabel: str) -> Figure:
    """One panel per key of ``panels`` (a scenario), each a dict label -> (steps (T,), values (seeds, T)):
    mean ± one standard deviation across seeds against env frames."""
    fig = _new_figure((4.5 * max(len(panels), 1), 3.4))
    for k, (name, curves) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for (label, (steps, values)), colour in zip(curves.items(), ROUTE_COLOURS * 4):
            mean, std = values.mean(0), values.std(0)
            ax.plot(steps, mean, label=label, color=colour)
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2, color=colour)
        ax.set(title=name, xlabel="env frames", ylabel=ylabel)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def bars_figure(labels: list[str], columns: list[tuple[str, list[tuple[float, float]]]]) -> Figure:
    """Bar panels sharing ``labels``: each column is (title, [(mean, ci half-width), ...]); NaN widths draw
    no error bar."""
    fig = _new_figure((4.2 * len(columns), 3.4))
    for k, (title, stats) in enumerate(columns):
        ax = fig.add_subplot(1, len(columns), k + 1)
        ax.bar(range(len(stats)), [s[0] for s in stats], yerr=[0 if np.isnan(s[1]) else s[1] for s in stats],
               capsize=3, color=ROUTE_COLOURS[0])
        ax.set_xticks(range(len(stats)), labels, fontsize=6, rotation=30, ha="right")
        ax.set_title(title)
    fig.tight_layout()
    return fig


def success_violation_figure(panels: dict[str, dict[str, tuple[float, float, float, float]]],
                             limit: float | None) -> Figure:
    """One panel per key of ``panels`` (a scenario), each a dict label -> (violation %, its CI half-width,
    success %, its CI half-width): one point with error bars per method, the per-step limit dashed."""
    fig = _new_figure((4.8 * max(len(panels), 1), 3.8))
    for k, (name, points) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for j, (label, (x, dx, y, dy)) in enumerate(points.items()):  # colour and marker tell the methods apart
            ax.errorbar(x, y, xerr=0 if np.isnan(dx) else dx, yerr=0 if np.isnan(dy) else dy, capsize=3,
                        fmt="osD^vPX*"[j // len(ROUTE_COLOURS) % 8], color=ROUTE_COLOURS[j % len(ROUTE_COLOURS)],
                        label=label)
        if limit is not None:
            ax.axvline(limit, color="grey", ls="--", lw=0.8)
        ax.set(title=f"{name}" + (" (dashed: the limit)" if limit is not None else ""),
               xlabel="held-out unsafe steps (%)", ylabel="success (%)")
        ax.legend(fontsize=6)
    fig.tight_layout()
    return fig


def violation_figure(panels: dict[str, dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]]) -> Figure:
    """One panel per key of ``panels`` (a scenario), each a dict label -> (iterations, violation rate, limit):
    the rate as a line and the limit it was held to dashed, in the same colour."""
    fig = _new_figure((4.5 * max(len(panels), 1), 3.4))
    for k, (name, curves) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for (label, (its, rate, limit)), colour in zip(curves.items(), ROUTE_COLOURS * 4):
            ax.plot(its, rate, color=colour, label=label)
            ax.plot(its, limit, color=colour, ls="--", lw=0.8)
        ax.set(title=f"{name} (dashed: limit)", xlabel="iteration", ylabel="training violation rate")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
