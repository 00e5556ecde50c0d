"""Where an episode's energy goes beyond the grid-optimal route's: the energy model's terms, driven vs planned.

The energy model (:class:`~quasinav.costs.EnergyModel`) is a sum of terms, so an episode's excess over the
oracle route splits exactly into them. Each held-out episode record (``episodes/<k>.json``) holds the driven
positions at every control step and the oracle's waypoints; on the episode's map:

* the **driven** energy is integrated step by step from the positions, at the realised speed, acceleration,
  turn rate and pitch, with the soil under the robot: base power x time, acceleration, speed losses
  (``k_v v^2``), terrain (rolling resistance + climbing) and turning (skid-steer scrub);
* the **oracle** energy is the route's, segment by segment at the nominal speed, as the planner prices it:
  base x time, speed losses and terrain; a planned route has no acceleration or turning term;
* with a planner margin (``algo.route_margin_deg`` > 0), the **margin** route is priced the same way: the
  cheapest route on the graph that keeps the margin (:func:`~quasinav.planning.margin_plan`), what the
  margin's detour alone costs; the driven excess over it is the driving's.

Both use :meth:`~quasinav.costs.EnergyModel.power_terms` with the soil, friction and grain factor at each
move's midpoint for its heading (:meth:`~quasinav.terrain.Scenario.effective_crr`), as the env does. The driven
sum is an estimate from 10 Hz positions (the env integrates the same model on the commanded motion), so it is
reported beside the episode's own energy. The oracle's own ``oracle_energy_J`` integrates each edge in
sub-steps, so the route's sum here is close to it, not equal.

Example:
    >>> import numpy as np
    >>> from quasinav.terrain import plane_scenario
    >>> sc = plane_scenario()  # flat asphalt
    >>> xy = np.column_stack([np.linspace(-4, 4, 101), np.zeros(101)])  # 0.8 m/s for 10 s
    >>> terms = driven_terms(sc, xy, dt=0.1)
    >>> round(terms["time_s"], 1), round(terms["base"], 0)
    (10.0, 600.0)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from quasinav.costs import EnergyModel
from quasinav.planning import margin_plan
from quasinav.terrain import make_scenario

__all__ = ["TERMS", "driven_terms", "route_terms", "episode_gap", "run_gaps", "reached_totals", "route_margin"]

TERMS = ("base", "acceleration", "speed_losses", "terrain", "turning")


def _priced(model: EnergyModel, scenario, start: np.ndarray, end: np.ndarray, duration: np.ndarray,
            accel: np.ndarray, omega: np.ndarray) -> dict[str, float]:
    """The energy (J) of each power term over moves ``start -> end`` (n, 2), each at constant power for
    ``duration`` (n,): at its realised speed and pitch, with the soil, friction and grain factor at its
    midpoint for its heading, as the env prices a step."""
    t = scenario.terrain
    z0, z1 = t.height_at(start[:, 0], start[:, 1]), t.height_at(end[:, 0], end[:, 1])
    d = end - start
    horizontal = np.linalg.norm(d, axis=1)
    length = np.hypot(horizontal, z1 - z0)
    mid = (start + end) / 2
    heading = np.arctan2(d[:, 1], d[:, 0])
    crr = scenario.effective_crr(mid[:, 0], mid[:, 1], heading)
    mu = t.sample(t.friction, mid[:, 0], mid[:, 1])
    terms = model.power_terms(speed=length / duration, accel=accel, omega=omega,
                              pitch=np.arctan2(z1 - z0, np.maximum(horizontal, 1e-9)), crr=crr, mu=mu)
    return {k: float(np.sum(np.broadcast_to(terms[k], duration.shape) * duration)) for k in TERMS}


def driven_terms(scenario, xy: np.ndarray, dt: float, model: EnergyModel | None = None) -> dict[str, float]:
    """The energy model's terms (J) integrated along driven positions ``xy`` (T + 1, 2), one step per ``dt`` s,
    plus ``time_s``, ``length_m`` and ``stopped_s`` (time below 0.05 m/s).

    The turn rate is the change of the direction of motion between moving steps, taken modulo pi (a switch to
    reversing is not a turn); a turn on the spot moves nothing and is not seen, so turning is a lower bound.
    """
    model = model or EnergyModel()
    xy = np.asarray(xy, np.float64)
    start, end = xy[:-1], xy[1:]
    z = scenario.terrain.height_at(xy[:, 0], xy[:, 1])
    length = np.linalg.norm(np.column_stack([end - start, np.diff(z)]), axis=1)
    speed = length / dt
    accel = np.diff(np.concatenate([[0.0], speed])) / dt
    d = end - start
    moving = np.linalg.norm(d, axis=1) > 1e-3  # the direction of motion is undefined while standing
    turn = np.angle(np.exp(2j * np.diff(np.arctan2(d[:, 1], d[:, 0])))) / 2  # wrapped to (-pi/2, pi/2]
    omega = np.zeros_like(speed)
    omega[1:] = np.where(moving[1:] & moving[:-1], turn / dt, 0.0)
    terms = _priced(model, scenario, start, end, np.full(len(speed), dt), accel, omega)
    return dict(terms, time_s=float(dt * len(speed)), length_m=float(length.sum()),
                stopped_s=float(dt * np.sum(speed < 0.05)))


def route_terms(scenario, waypoints: np.ndarray, model: EnergyModel | None = None,
                speed: float | None = None) -> dict[str, float]:
    """The same terms (J) of the planned route through ``waypoints`` at ``speed`` (default: the nominal speed the
    planner assumes), with no acceleration or turning (the planner prices neither), plus ``time_s`` and
    ``length_m``."""
    model = model or EnergyModel()
    speed = model.config.nominal_speed if speed is None else speed
    if not speed > 0:
        raise ValueError(f"the route's speed must be > 0 m/s, got {speed}")
    xy = np.asarray(waypoints, np.float64)
    z = scenario.terrain.height_at(xy[:, 0], xy[:, 1])
    length = np.linalg.norm(np.column_stack([np.diff(xy, axis=0), np.diff(z)]), axis=1)
    duration = length / speed
    zeros = np.zeros_like(length)
    terms = _priced(model, scenario, xy[:-1], xy[1:], duration, zeros, zeros)
    return dict(terms, time_s=float(duration.sum()), length_m=float(length.sum()))


def episode_gap(scenario, record: dict, dt: float, route_speed: float | None = None, margin_deg: float = 0.0) -> dict:
    """Driven and oracle terms of one episode record (``positions``, ``oracle_waypoints``, ``row``), the oracle
    route priced at ``route_speed`` (default: the nominal speed); with ``margin_deg`` > 0 also the ``margin``
    route's (from the first driven position to the oracle route's end), at the same speed."""
    positions, oracle_route = np.asarray(record["positions"]), np.asarray(record["oracle_waypoints"])
    gap = dict(driven=driven_terms(scenario, positions, dt),
               oracle=route_terms(scenario, oracle_route, speed=route_speed), measured_J=record["row"]["energy_J"],
               oracle_J=record["row"]["oracle_energy_J"], reached=bool(record["row"]["reached"]))
    if margin_deg > 0:
        route = margin_plan(scenario, positions[0], oracle_route[-1], margin_deg).waypoints
        gap["margin"] = route_terms(scenario, route, speed=route_speed)
    return gap


def route_margin(cfg) -> float:
    """The degrees a run's planner keeps inside the safety limits (``algo.route_margin_deg``; 0 for runs archived
    before the setting existed)."""
    return float(OmegaConf.select(cfg, "algo.route_margin_deg", default=0.0))


def run_gaps(run_dir, route_speed: float | None = None):
    """A run's ``config.yaml`` and ``(index, episode_gap)`` for each episode its evaluation recorded
    (``<run_dir>/episodes/<k>.json``), in episode order, each priced on its own map (the oracle route at
    ``route_speed``, default the nominal speed; the margin route at the run's ``algo.route_margin_deg``)."""
    run_dir = Path(run_dir)
    cfg = OmegaConf.load(run_dir / "config.yaml")
    files = sorted((run_dir / "episodes").glob("*.json"), key=lambda p: int(p.stem))
    if not files:
        raise FileNotFoundError(f"no episodes/<k>.json below {run_dir}: evaluate the run first")
    margin = route_margin(cfg)
    gaps = []
    for path in files:
        record = json.loads(path.read_text())
        scenario = make_scenario(cfg.scenario.name, record["map_seed"], **dict(cfg.scenario.params))
        gaps.append((record["index"], episode_gap(scenario, record, 1.0 / cfg.env.control_hz, route_speed, margin)))
    return cfg, gaps


def reached_totals(gaps) -> dict[str, dict[str, float]]:
    """``{side: {term or "time_s" | "length_m": sum}}`` over the episodes of ``gaps`` (as :func:`run_gaps` gives
    them) that reached the goal, with ``"episodes"``: how many; ValueError if none did. Sides: ``driven``,
    ``oracle`` and, where the gaps have it, ``margin``."""
    reached = [g for _, g in gaps if g["reached"]]
    if not reached:
        raise ValueError("no episode reached the goal: there is no route-to-route comparison to make")
    sides = [side for side in ("driven", "margin", "oracle") if side in reached[0]]
    return {side: dict({k: sum(g[side][k] for g in reached) for k in (*TERMS, "time_s", "length_m")},
                       episodes=len(reached)) for side in sides}
