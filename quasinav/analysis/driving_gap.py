"""Where an episode's energy goes beyond the grid-optimal route's: the energy model's terms, driven vs planned.

The energy model (:class:`~quasinav.costs.EnergyModel`) is a sum of terms, so an episode's excess over the
oracle route splits exactly into them. Each held-out episode record (``episodes/<k>.json``) holds the driven
positions at every control step and the oracle's waypoints; on the episode's map:

* the **driven** energy is integrated step by step from the positions, at the realised speed, acceleration,
  turn rate and pitch, with the soil under the robot: base power x time, acceleration, speed losses
  (``k_v v^2``), terrain (rolling resistance + climbing) and turning (skid-steer scrub);
* the **oracle** energy is the route's, segment by segment at the nominal speed, as the planner prices it:
  base x time, speed losses and terrain; a planned route has no acceleration or turning term.

The driven sum is an estimate from 10 Hz positions (the env integrates the same model on the commanded
motion), so it is reported beside the episode's own energy.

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

import numpy as np

from quasinav.costs import EnergyModel

__all__ = ["TERMS", "driven_terms", "route_terms", "episode_gap"]

TERMS = ("base", "acceleration", "speed_losses", "terrain", "turning")


def _ground(scenario, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = scenario.terrain
    z = t.height_at(xy[:, 0], xy[:, 1])
    return z, t.sample(t.rolling_resistance, xy[:, 0], xy[:, 1]), t.sample(t.friction, xy[:, 0], xy[:, 1])


def driven_terms(scenario, xy: np.ndarray, dt: float, model: EnergyModel | None = None) -> dict[str, float]:
    """The energy model's terms (J) integrated along driven positions ``xy`` (T + 1, 2), one step per ``dt`` s,
    plus ``time_s``, ``length_m`` and ``stopped_s`` (time below 0.05 m/s)."""
    model = model or EnergyModel()
    c, robot = model.config, model.robot
    xy = np.asarray(xy, np.float64)
    z, crr, mu = _ground(scenario, xy)
    step = np.diff(np.column_stack([xy, z]), axis=0)
    horizontal = np.linalg.norm(step[:, :2], axis=1)
    length = np.linalg.norm(step, axis=1)
    speed = length / dt
    accel = np.diff(np.concatenate([[0.0], speed])) / dt
    heading = np.unwrap(np.arctan2(step[:, 1], step[:, 0]))
    moving = horizontal > 1e-3  # heading is undefined while standing
    omega = np.zeros_like(speed)
    turn = np.diff(heading) / dt
    omega[1:] = np.where(moving[1:] & moving[:-1], turn, 0.0)
    pitch = np.arctan2(step[:, 2], np.maximum(horizontal, 1e-9))
    crr, mu = crr[:-1], mu[:-1]  # the soil the step starts on
    m = robot.mass
    return dict(
        base=float(c.p_base * dt * len(speed)),
        acceleration=float(np.sum(np.maximum(m * accel * speed, 0.0) / c.eta) * dt),
        speed_losses=float(np.sum(c.k_v * speed**2) * dt),
        terrain=float(np.sum(np.maximum(m * c.g * (crr * np.cos(pitch) + np.sin(pitch)) * speed, 0.0) / c.eta) * dt),
        turning=float(np.sum(mu * m * c.g * (robot.wheelbase / 2) * np.abs(omega) / c.eta) * dt),
        time_s=float(dt * len(speed)), length_m=float(length.sum()), stopped_s=float(dt * np.sum(speed < 0.05)),
    )


def route_terms(scenario, waypoints: np.ndarray, model: EnergyModel | None = None) -> dict[str, float]:
    """The same terms (J) of the planned route through ``waypoints`` at the nominal speed (no acceleration or
    turning: the planner prices neither), plus ``time_s`` and ``length_m``."""
    model = model or EnergyModel()
    c, m = model.config, model.robot.mass
    xy = np.asarray(waypoints, np.float64)
    z, crr, _ = _ground(scenario, xy)
    horizontal = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    dz = np.diff(z)
    length = np.hypot(horizontal, dz)
    time = length / c.nominal_speed
    return dict(base=float(c.p_base * time.sum()), acceleration=0.0,
                speed_losses=float(c.k_v * c.nominal_speed**2 * time.sum()),
                terrain=float(np.sum(np.maximum(m * c.g * (crr[:-1] * horizontal + dz), 0.0)) / c.eta), turning=0.0,
                time_s=float(time.sum()), length_m=float(length.sum()))


def episode_gap(scenario, record: dict, dt: float) -> dict:
    """Driven and oracle terms of one episode record (``positions``, ``oracle_waypoints``, ``row``)."""
    driven = driven_terms(scenario, np.asarray(record["positions"]), dt)
    oracle = route_terms(scenario, np.asarray(record["oracle_waypoints"]))
    return dict(driven=driven, oracle=oracle, measured_J=record["row"]["energy_J"],
                oracle_J=record["row"]["oracle_energy_J"], reached=bool(record["row"]["reached"]))
