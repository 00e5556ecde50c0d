"""Backend-agnostic calibration experiments: the same scripted trials on any :class:`TerrainNavEnv` backend.

``make_env(scenario)`` builds a one-env backend on a scenario (e.g. ``lambda sc: HuskyTerrainEnv(sc,
max_steps=10_000)``). Trials run on analytic planes (:func:`~quasinav.terrain.analytic.plane_scenario`);
friction is overridden by filling the map stack's ``friction`` field, which both backends read every step.
``scripts/calibrate_twin.py`` runs them on PyBullet to fit :class:`~quasinav.envs.kinematics.TwinConstants`
and on the twin to check the fit.

Example:
    >>> from quasinav.envs.twin import TwinTerrainEnv
    >>> make = lambda sc: TwinTerrainEnv(sc, max_steps=10_000)
    >>> step_response(make, [(3, 1.0, 0.0)], mu=0.7).shape
    torch.Size([3, 3])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDictBase

from quasinav.terrain.analytic import plane_scenario
from quasinav.envs.base import TerrainNavEnv

__all__ = ["SPEED_SCHEDULE", "TURN_SCHEDULE", "schedule_commands", "step_response", "climb_progress",
           "stays_upright", "bisect_angle"]

EnvFactory = Callable[..., TerrainNavEnv]

# (steps, v, omega) blocks of the step-response trials: straight speed steps; turns in place, arcs and stops
SPEED_SCHEDULE = ((15, 0.5, 0.0), (15, 1.0, 0.0), (15, 0.0, 0.0), (15, -0.6, 0.0), (15, 0.0, 0.0))
TURN_SCHEDULE = ((15, 0.8, 0.0), (15, 0.0, 0.0), (15, 0.0, 1.0), (15, 0.0, 0.0), (15, 0.5, 0.5), (15, 0.0, 0.0),
                 (15, 1.0, -1.5), (15, 0.0, 0.0))


def _run(env: TerrainNavEnv, commands: torch.Tensor) -> TensorDictBase:
    """Step ``env`` (one env) through ``commands (T, 2)`` ignoring ``done``; its pose, velocity and attitude
    after each step, stacked ``(T,)``."""
    td = env.reset()
    out = []
    for cmd in commands:
        td = env.step(td.set("action", cmd[None].to(env.device)))["next"]
        out.append(td.select("pose", "velocity", "attitude").clone())
    return torch.cat(out)


def _upright(obs, slope_deg: float) -> bool:
    """Whether the body's up axis stayed within about 60 deg of the plane's normal throughout the trial."""
    return bool(obs["attitude"][:, 2].min() > 0.5 * math.cos(math.radians(slope_deg)))


def _plane(slope_deg: float, **kwargs):
    return plane_scenario(gradient=(math.tan(math.radians(slope_deg)), 0.0), **kwargs)


def schedule_commands(schedule: Sequence) -> torch.Tensor:
    """The ``(T, 2)`` commands of ``(steps, v, omega)`` blocks."""
    return torch.cat([torch.tensor([[v, w]]).expand(n, 2) for n, v, w in schedule])


def step_response(make_env: EnvFactory, schedule: Sequence, mu: float) -> torch.Tensor:
    """Realised body-frame velocity ``(T, 3)`` (forward, lateral, yaw rate) under ``schedule`` on flat
    ground of friction ``mu``."""
    env = make_env(plane_scenario(start=(0.0, 0.0), goal=(1.0, 0.0)))
    try:
        env.maps.fields["friction"].fill_(mu)
        return _run(env, schedule_commands(schedule))["velocity"].cpu()
    finally:
        env.close()


def climb_progress(make_env: EnvFactory, slope_deg: float, mu: float, speed: float = 0.5, steps: int = 80) -> float:
    """Fraction of the commanded distance gained up an asphalt plane of ``slope_deg`` with friction ``mu``
    (negative: slid back), driving straight uphill at ``speed``; 0 if the robot tipped over."""
    env = make_env(_plane(slope_deg, soil="asphalt", start=(-4.0, 0.0), goal=(5.0, 0.0)))
    try:
        env.maps.fields["friction"].fill_(mu)
        obs = _run(env, torch.tensor([[speed, 0.0]]).expand(steps, 2))
        start = env.maps.scenarios[0].start[0]
        dt = env.settings.control_dt
        return (float(obs["pose"][-1, 0]) - start) / (speed * steps * dt) if _upright(obs, slope_deg) else 0.0
    finally:
        env.close()


def stays_upright(make_env: EnvFactory, slope_deg: float, yaw: float, mu: float, steps: int = 20) -> bool:
    """Whether the robot, parked (command 0) on a plane of ``slope_deg`` rising along +x with heading
    ``yaw`` (0: nose up, pi: nose down, pi/2: side-on), stays within about 60 deg of the plane's normal."""
    env = make_env(_plane(slope_deg, soil="asphalt", start=(0.0, 0.0), goal=(math.cos(yaw), math.sin(yaw))))
    try:
        env.maps.fields["friction"].fill_(mu)
        obs = _run(env, torch.zeros(steps, 2))
        return _upright(obs, slope_deg)
    finally:
        env.close()


def bisect_angle(passes: Callable[[float], bool], low: float, high: float, tol: float = 0.5) -> float:
    """Largest angle (deg) in ``[low, high]`` at which ``passes`` holds, to ``tol``, assuming it holds below
    a threshold and fails above it; ``passes(low)`` must hold and ``passes(high)`` must fail.

    >>> round(bisect_angle(lambda a: a < 30.2, 0.0, 60.0, tol=0.1), 1)
    30.2
    """
    if not passes(low) or passes(high):
        raise ValueError(f"the angle threshold does not lie in [{low}, {high}]")
    while high - low > tol:
        mid = (low + high) / 2
        low, high = (mid, high) if passes(mid) else (low, mid)
    return (low + high) / 2
