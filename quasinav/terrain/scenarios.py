"""The three seeded scenarios of the paper, as pure functions of (name, seed, overrides).

* ``"undulating"`` -- rolling multi-soil terrain (95th-percentile slope about 15 deg) with a mud/sand
  patch on the direct route and firmer soil around it: tests the soil-versus-distance trade-off of
  C_energy and rocks to avoid.
* ``"hill"`` -- a Gaussian hill across the start-goal line on a gentle tilt (start and goal at different
  heights), part of its crest steeper than the 25 deg unsafe limit: tests uphill-versus-downhill
  asymmetry (kappa_up > kappa_down) and the safety constraint; going around is cheaper than over.
* ``"directional"`` -- a band of directional terrain (ploughed rows / vegetation lay) whose grain runs
  against the start->goal direction, inside firmer terrain whose grain runs with it: rolling resistance is
  scaled by ``f_direction = 1 + kappa * max(0, -cos(heading - grain))``, so A->B and B->A differ and the
  cheap route from start to goal leaves the band first, while the way back runs straight down it.

Every scenario is 160 x 160 cells at 0.25 m (39.75 m square) by default, start and goal about 24 m apart.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

import numpy as np

from quasinav.costs.constants import RobotConstants, SafetyConfig, ScenarioCostConfig
from quasinav.costs.scenario_costs import SCENARIO_KINDS, ScenarioCosts
from quasinav.terrain.map import TerrainMap
from quasinav.terrain.soils import soil_index

__all__ = ["Scenario", "ScenarioParams", "make_scenario", "SCENARIO_NAMES"]

SCENARIO_NAMES = SCENARIO_KINDS


@dataclass(frozen=True)
class ScenarioParams:
    """Generator constants; ``make_scenario(name, seed, **overrides)`` overrides them by name."""

    size: int = 160  # cells per side (39.75 m at 0.25 m: starts sit about 6 m inside the failure margin)
    resolution: float = 0.25  # m
    margin: float = 2.0  # m kept free between robot and map border
    goal_radius: float = 1.0  # m
    start_goal_offset: float = 12.0  # |x| of default start and goal
    # undulating
    correlation_length: float = 4.0  # m
    slope_p95_deg: float = 15.0
    micro_roughness: float = 0.02  # m amplitude of the high-frequency component
    n_rocks: int = 12
    # hill
    hill_height: float = 5.0  # m, sampled in [0.9, 1.1] x this
    hill_sigma: float = 6.0  # m
    tilt: float = 0.06  # rise per metre along x (start low, goal high)
    # directional
    band_half_width: float = 4.0  # m
    band_softness: float = 0.75  # m, width of the grain transition
    kappa_direction: float = 1.0


@dataclass(frozen=True, eq=False)
class Scenario:
    """A generated scenario: terrain, default start/goal, grain field and the cost/safety constants."""

    name: str
    seed: int
    terrain: TerrainMap
    start: tuple[float, float]
    goal: tuple[float, float]
    params: ScenarioParams
    grain: np.ndarray | None = None  # (Nx, Ny) direction (rad) of easy travel, directional scenario only
    cost_config: ScenarioCostConfig = field(default_factory=ScenarioCostConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    @property
    def costs(self) -> ScenarioCosts:
        return ScenarioCosts(self.cost_config)

    @property
    def goal_radius(self) -> float:
        return self.params.goal_radius

    @property
    def free_mask(self) -> np.ndarray:
        """Cells a start or goal may occupy: safe slope, and the robot's body clear of every obstacle (the
        planners' rule, :func:`~quasinav.planning.build_cost_graph`)."""
        clearance = RobotConstants().width / 2
        return (self.terrain.slope <= self.safety.unsafe_slope) & ~self.terrain.obstacle_clearance_mask(clearance)

    def effective_crr(self, x, y, heading):
        """Rolling resistance felt when driving with ``heading`` at (x, y): Crr(s), times f_direction on grain."""
        crr = self.terrain.sample(self.terrain.rolling_resistance, x, y)
        if self.grain is None:
            return crr
        return crr * self.costs.direction_factor(np.asarray(heading), self.terrain.sample(self.grain, x, y))

    def sample_start_goal(self, rng: np.random.Generator, min_distance: float = 15.0, max_tries: int = 1000):
        """A random free (start, goal) pair at least ``min_distance`` m apart, respecting the scenario layout.

        Hill and directional pairs start left (x < 0) and end right (x > 0), so they cross the hill/band.
        """
        x_min, x_max, y_min, y_max = self.terrain.extent
        m = self.params.margin + 1.0
        free = self.free_mask
        for _ in range(max_tries):
            if self.name == "undulating":
                s, g = rng.uniform([x_min + m, y_min + m], [x_max - m, y_max - m], size=(2, 2))
            else:
                off = self.params.start_goal_offset
                s = np.array([rng.uniform(-off - 1.5, -off + 3.0), rng.uniform(-5.0, 5.0)])
                g = np.array([rng.uniform(off - 3.0, off + 1.5), rng.uniform(-5.0, 5.0)])
                s, g = s + self.terrain.center, g + self.terrain.center
            if np.linalg.norm(g - s) < min_distance:
                continue
            if free[self.terrain.cell_of(*s)] and free[self.terrain.cell_of(*g)]:
                return (float(s[0]), float(s[1])), (float(g[0]), float(g[1]))
        raise RuntimeError(f"no free start/goal pair found in {max_tries} tries on {self.name!r} seed {self.seed}")


# ---------------------------------------------------------------------------------------------- helpers
def _lowpass_noise(rng: np.random.Generator, n: int, resolution: float, correlation_length: float) -> np.ndarray:
    """Gaussian-filtered white noise (FFT), zero mean, unit std."""
    k = np.fft.fftfreq(n, d=resolution)
    kk = k[:, None] ** 2 + k[None, :] ** 2
    spectrum = np.fft.fft2(rng.standard_normal((n, n))) * np.exp(-2 * (math.pi * correlation_length / 2) ** 2 * kk)
    field_ = np.fft.ifft2(spectrum).real
    return (field_ - field_.mean()) / field_.std()


def _scale_to_slope(heights: np.ndarray, resolution: float, slope_p95_deg: float) -> np.ndarray:
    gx, gy = np.gradient(heights, resolution)
    p95 = np.percentile(np.hypot(gx, gy), 95)
    return heights * math.tan(math.radians(slope_p95_deg)) / p95


def _grid(p: ScenarioParams) -> tuple[np.ndarray, np.ndarray]:
    c = (np.arange(p.size) - (p.size - 1) / 2) * p.resolution
    return np.meshgrid(c, c, indexing="ij")


def _rocks(rng, p: ScenarioParams, keep_clear: list[tuple[float, float]], n: int) -> np.ndarray:
    half = (p.size - 1) / 2 * p.resolution - p.margin
    rocks = []
    while len(rocks) < n:
        x, y = rng.uniform(-half, half, size=2)
        if all(math.hypot(x - cx, y - cy) > 3.0 for cx, cy in keep_clear):
            rocks.append((x, y, rng.uniform(0.3, 0.6)))
    return np.array(rocks, dtype=np.float32).reshape(-1, 3)


def _classes_from_field(values: np.ndarray, names: list[str], quantiles: list[float]) -> np.ndarray:
    cuts = np.quantile(values, quantiles)
    return np.array([soil_index(n) for n in names], dtype=np.uint8)[np.digitize(values, cuts)]


# ---------------------------------------------------------------------------------------------- generators
def _undulating(rng, p: ScenarioParams):
    x, y = _grid(p)
    h = _scale_to_slope(_lowpass_noise(rng, p.size, p.resolution, p.correlation_length), p.resolution, p.slope_p95_deg)
    h += p.micro_roughness * _lowpass_noise(rng, p.size, p.resolution, 0.3)
    soil_field = _lowpass_noise(rng, p.size, p.resolution, 3.0)
    classes = _classes_from_field(soil_field, ["asphalt", "gravel", "grass", "sand"], [0.15, 0.45, 0.8])
    # a soft-soil patch on the direct route: the shortcut costs more than firm ground around it
    cy = rng.uniform(-2.0, 2.0)
    patch = (x / 6.0) ** 2 + ((y - cy) / 3.5) ** 2 <= 1.0
    classes[patch] = soil_index("mud")
    start, goal = (-p.start_goal_offset, 0.0), (p.start_goal_offset, 0.0)
    return h, classes, _rocks(rng, p, [start, goal], p.n_rocks), start, goal, None


def _hill(rng, p: ScenarioParams):
    x, y = _grid(p)
    height = p.hill_height * rng.uniform(0.9, 1.1)
    sigma = p.hill_sigma * rng.uniform(0.9, 1.1)
    cx, cy = rng.uniform(-1.5, 1.5, size=2)
    h = height * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma**2)) + p.tilt * x
    h += 0.15 * _lowpass_noise(rng, p.size, p.resolution, p.correlation_length)
    classes = _classes_from_field(_lowpass_noise(rng, p.size, p.resolution, 3.0), ["grass", "gravel"], [0.75])
    start, goal = (-p.start_goal_offset, rng.uniform(-1.0, 1.0)), (p.start_goal_offset, rng.uniform(-1.0, 1.0))
    return h, classes, _rocks(rng, p, [start, goal], p.n_rocks // 3), start, goal, None


def _directional(rng, p: ScenarioParams):
    x, y = _grid(p)
    h = _scale_to_slope(_lowpass_noise(rng, p.size, p.resolution, p.correlation_length), p.resolution, 6.0)
    angle = rng.uniform(-0.1, 0.1)
    offset = rng.uniform(-1.0, 1.0)
    across = -math.sin(angle) * x + math.cos(angle) * y - offset  # signed distance from the band axis
    inside = 0.5 * (1 - np.tanh((np.abs(across) - p.band_half_width) / p.band_softness))  # 1 in the band
    # grain: against the route (angle + pi) inside, with it (angle) outside; blend through the unit vector
    gx, gy = math.cos(angle) * (1 - 2 * inside), math.sin(angle) * (1 - 2 * inside)
    gy = gy + 1e-3 * np.sign(across + 1e-9)  # break the tie where the two directions cancel
    grain = np.arctan2(gy, gx).astype(np.float32)
    classes = np.where(inside > 0.5, soil_index("sand"), soil_index("grass")).astype(np.uint8)
    start = (-p.start_goal_offset, offset)
    goal = (p.start_goal_offset, offset)
    return h, classes, np.zeros((0, 3), np.float32), start, goal, grain


_GENERATORS = {"undulating": _undulating, "hill": _hill, "directional": _directional}


def make_scenario(name: str, seed: int = 0, **overrides) -> Scenario:
    """Generate scenario ``name`` deterministically from ``seed``; ``overrides`` replace :class:`ScenarioParams`.

    Example:
        >>> sc = make_scenario("hill", seed=3)
        >>> sc.terrain.shape, sc.start[0] < 0 < sc.goal[0]
        ((160, 160), True)
        >>> bool((make_scenario("hill", seed=3).terrain.heights == sc.terrain.heights).all())
        True
    """
    if name not in _GENERATORS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {SCENARIO_NAMES}")
    known = {f.name for f in fields(ScenarioParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown scenario parameter(s) {unknown}; expected some of {sorted(known)}")
    params = ScenarioParams(**overrides)
    if params.size < 16 or params.resolution <= 0:
        raise ValueError(f"need size >= 16 and resolution > 0, got size={params.size}, resolution={params.resolution}")
    rng = np.random.default_rng([seed, SCENARIO_NAMES.index(name)])
    heights, classes, obstacles, start, goal, grain = _GENERATORS[name](rng, params)
    terrain = TerrainMap(heights - heights.min(), classes, params.resolution, obstacles=obstacles)
    cost_config = ScenarioCostConfig(kappa_direction=params.kappa_direction)
    scenario = Scenario(name, seed, terrain, start, goal, params, grain, cost_config)
    free = scenario.free_mask
    return dataclasses.replace(scenario, start=_nearest_free(terrain, free, start), goal=_nearest_free(terrain, free, goal))


def _nearest_free(terrain: TerrainMap, free: np.ndarray, point) -> tuple[float, float]:
    """``point`` if its cell is free, else the centre of the nearest free cell (a rare noise-made steep cell)."""
    i, j = terrain.cell_of(*point)
    if free[i, j]:
        return float(point[0]), float(point[1])
    cells = np.argwhere(free)
    k = np.argmin((cells[:, 0] - i) ** 2 + (cells[:, 1] - j) ** 2)
    x, y = terrain.xy_of(*cells[k])
    return float(x), float(y)
