"""Fit the twin's :class:`~quasinav.envs.kinematics.TwinConstants` to the PyBullet Husky, then check the fit.

Trials (:mod:`quasinav.validation.twin_calibration`, identical on both backends):

1. climbable slope per soil: the steepest plane (bisection, 0.5 deg) up which the robot still gains half
   the commanded distance at 0.5 m/s over 8 s; ``traction_scale`` is the least-squares fit of
   ``atan(traction_scale * mu)`` to it;
2. tip angles: the steepest plane the parked robot survives (mu = 3, so it cannot slide first) nose up,
   nose down and side-on;
3. body outline: the robot's extent from its origin, from horizontal rays cast at the parked PyBullet Husky
   from the four sides (``rayTestBatch``; the rock-contact rectangle of the twin);
4. step responses: straight speed steps on mu = 2 ground (the wheel-torque cap, not traction, limits
   the acceleration) fit ``tau_v, accel_max``; turns, arcs and stops on grass fit ``tau_omega,
   yaw_accel_max`` (least squares on the 10 Hz velocity samples, with the twin's own update functions).

Then the same trials run on the twin with the fitted (rounded) constants. Writes ``results/twin_calibration.md``.

Usage:
    python scripts/calibrate_twin.py [--out results/twin_calibration.md]
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import math
import os
import platform
import sys
import time
from dataclasses import asdict

import numpy as np
import torch
from scipy.optimize import minimize, minimize_scalar

from quasinav.costs import EnergyConfig
from quasinav.envs import HuskyTerrainEnv
from quasinav.terrain.analytic import plane_scenario
from quasinav.validation.twin_calibration import (SPEED_SCHEDULE, TURN_SCHEDULE, bisect_angle, climb_progress,
                                       schedule_commands, stays_upright, step_response)
from quasinav.envs.kinematics import TwinConstants, lag_step, traction_accel
from quasinav.envs.twin import TwinTerrainEnv
from quasinav.terrain import SOILS, soil_index
from quasinav.analysis.reports import script_command, write_report

TIP_DIRECTIONS = {"tip_pitch_up_deg": 0.0, "tip_pitch_down_deg": math.pi, "tip_roll_deg": math.pi / 2}
TIP_MU = 3.0  # friction of the tip trials: above tan(65 deg), so the parked robot tips before it slides
STEP_MU = 2.0  # friction of the straight step-response trial
CLIMB_PASS = 0.5  # fraction of the commanded distance that counts as "climbed"


def pybullet_env(scenario):
    return HuskyTerrainEnv(scenario, max_steps=10_000)


def twin_env(constants: TwinConstants):
    return lambda scenario: TwinTerrainEnv(scenario, max_steps=10_000, constants=constants)


def climbable(make_env, mu: float, tol: float) -> float:
    return bisect_angle(lambda a: climb_progress(make_env, a, mu) >= CLIMB_PASS, 2.0, 45.0, tol)


def tip_angle(make_env, yaw: float, tol: float) -> float:
    return bisect_angle(lambda a: stays_upright(make_env, a, yaw, TIP_MU), 15.0, 65.0, tol)


def husky_outline(rows: int = 30) -> tuple[float, float]:
    """Half-length and half-width (m) of the parked PyBullet Husky on flat ground, from rays cast at it."""
    env = pybullet_env(plane_scenario(start=(0.0, 0.0), goal=(1.0, 0.0)))
    try:
        env.reset()
        world = env.worlds[0]
        (x0, y0, z0), _ = world.client.getBasePositionAndOrientation(world.body)
        across, up = np.meshgrid(np.linspace(-0.8, 0.8, 2 * rows + 1), z0 + np.linspace(0.02, 0.6, rows))
        extents = []
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                ends = np.zeros((across.size, 2, 3))
                ends[:, :, 1 - axis] = (x0, y0)[1 - axis] + across.reshape(-1, 1)
                ends[:, :, 2] = up.reshape(-1, 1)
                ends[:, 0, axis] = (x0, y0)[axis] + 3.0 * sign
                ends[:, 1, axis] = (x0, y0)[axis]
                hits = world.client.rayTestBatch(ends[:, 0].tolist(), ends[:, 1].tolist())
                extents.append(max(sign * (h[3][axis] - (x0, y0)[axis]) for h in hits if h[0] == world.body))
        return (extents[0] + extents[1]) / 2, (extents[2] + extents[3]) / 2
    finally:
        env.close()


def simulate(commands: torch.Tensor, tau: float, rate_max: float, grip: float | None, dt: float) -> torch.Tensor:
    """The twin's flat-ground response of one velocity channel to ``commands (T,)`` (grip None: yaw rate)."""
    value, out = torch.zeros(()), []
    for cmd in commands:
        new, rate = lag_step(value, cmd, tau, rate_max, dt)
        value = new if grip is None else value + traction_accel(rate, torch.zeros(()), torch.tensor(grip)) * dt
        out.append(value)
    return torch.stack(out)


def fit_lag(commands, measured, grip, dt, start) -> tuple[float, float]:
    """Least-squares (tau, rate_max) of one channel, searched in log space."""
    def rms(params):
        tau, rate = np.exp(params)
        return float((simulate(commands, tau, rate, grip, dt) - measured).pow(2).mean().sqrt())

    best = minimize(rms, np.log(start), method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-5})
    tau, rate = np.exp(best.x)
    return float(tau), float(rate)


def three_digits(x: float) -> float:
    return float(f"{x:.3g}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="results/twin_calibration.md")
    parser.add_argument("--tol", type=float, default=0.5, help="bisection tolerance, degrees")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.time()
    dt, g = 0.1, EnergyConfig().g
    soils = sorted(SOILS, key=lambda s: s.mu)

    climb_pb = {s.name: climbable(pybullet_env, s.mu, args.tol) for s in soils}
    mus = np.array([s.mu for s in soils])
    angles = np.array([climb_pb[s.name] for s in soils])
    scale = minimize_scalar(lambda c: float(np.sum((np.degrees(np.arctan(c * mus)) - angles) ** 2)),
                            bounds=(0.3, 3.0), method="bounded").x
    tips_pb = {name: tip_angle(pybullet_env, yaw, args.tol) for name, yaw in TIP_DIRECTIONS.items()}
    half_length, half_width = husky_outline()
    grass = SOILS[soil_index("grass")].mu
    speed_pb = step_response(pybullet_env, SPEED_SCHEDULE, STEP_MU)
    turn_pb = step_response(pybullet_env, TURN_SCHEDULE, grass)
    speed_cmd, turn_cmd = schedule_commands(SPEED_SCHEDULE), schedule_commands(TURN_SCHEDULE)
    tau_v, accel_max = fit_lag(speed_cmd[:, 0], speed_pb[:, 0], scale * STEP_MU * g, dt, (0.1, 5.0))
    tau_w, yaw_accel = fit_lag(turn_cmd[:, 1], turn_pb[:, 2], None, dt, (0.1, 5.0))
    fitted = TwinConstants(**{k: three_digits(v) for k, v in dict(
        tau_v=tau_v, accel_max=accel_max, tau_omega=tau_w, yaw_accel_max=yaw_accel, traction_scale=scale,
        **tips_pb, half_length=half_length, half_width=half_width).items()})
    pybullet_s = time.time() - t0

    # the same trials on the twin with the fitted constants
    twin = twin_env(fitted)
    climb_tw = {s.name: climbable(twin, s.mu, args.tol) for s in soils}
    tips_tw = {name: tip_angle(twin, yaw, args.tol) for name, yaw in TIP_DIRECTIONS.items()}
    speed_tw = step_response(twin, SPEED_SCHEDULE, STEP_MU)
    turn_tw = step_response(twin, TURN_SCHEDULE, grass)

    def rms(a, b):
        return float((a - b).pow(2).mean().sqrt())

    lines = [
        "# Twin calibration against the PyBullet Husky",
        "",
        f"- command: `{script_command(__file__, argv)}`",
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
        f"- machine: {platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
        f"(shared), Python {platform.python_version()}, torch {torch.__version__}, pybullet "
        f"{importlib.metadata.version('pybullet')}, 1 torch thread",
        f"- runtime: {pybullet_s:.0f} s of PyBullet trials, {time.time() - t0 - pybullet_s:.0f} s of twin trials",
        "- PyBullet: `HuskyTerrainEnv` defaults (120 Hz physics, 10 Hz control, 40 N m wheel cap, yaw-rate PI);"
        " trials from `quasinav/validation/twin_calibration.py`",
        "",
        "## Fitted constants",
        "",
        "```python",
        f"TwinConstants({', '.join(f'{k}={v!r}' for k, v in asdict(fitted).items())})",
        "```",
        "",
        f"The defaults in `quasinav/envs/kinematics.py` {'match' if fitted == TwinConstants() else 'DO NOT match'}"
        " these values.",
        "",
        f"## 1. Climbable slope per soil (pass: >= {CLIMB_PASS:.0%} of 4 m commanded at 0.5 m/s, bisection "
        f"{args.tol} deg)",
        "",
        f"traction_scale = {scale:.4f} (least squares of atan(traction_scale * mu) on the PyBullet angles)",
        "",
        "| soil | mu | atan(mu) deg | PyBullet deg | twin deg | twin - PyBullet |",
        "|---|---|---|---|---|---|",
        *(f"| {s.name} | {s.mu:.2f} | {math.degrees(math.atan(s.mu)):.1f} | {climb_pb[s.name]:.1f} | "
          f"{climb_tw[s.name]:.1f} | {climb_tw[s.name] - climb_pb[s.name]:+.1f} |" for s in soils),
        "",
        f"## 2. Tip angles (parked 2 s, mu = {TIP_MU}: stays within about 60 deg of the plane normal)",
        "",
        "| direction | PyBullet deg | twin deg |",
        "|---|---|---|",
        *(f"| {name.removeprefix('tip_').removesuffix('_deg')} | {tips_pb[name]:.1f} | {tips_tw[name]:.1f} |"
          for name in TIP_DIRECTIONS),
        "",
        f"## 3. Body outline (rays at the parked robot): half-length {half_length:.4f} m, half-width "
        f"{half_width:.4f} m",
        "",
        "## 4. Step responses (10 Hz samples)",
        "",
        f"Speed steps {SPEED_SCHEDULE} (steps, v, omega) on mu = {STEP_MU}: fitted tau_v = {tau_v:.4f} s, "
        f"accel_max = {accel_max:.3f} m/s^2.",
        f"Turns {TURN_SCHEDULE} on grass (mu = {grass}): fitted tau_omega = {tau_w:.4f} s, "
        f"yaw_accel_max = {yaw_accel:.3f} rad/s^2.",
        "",
        "| trial | channel | RMS twin - PyBullet | RMS of PyBullet signal |",
        "|---|---|---|---|",
        *(f"| {trial} | {channel} | {rms(tw[:, i], pb[:, i]):.3f} | {pb[:, i].pow(2).mean().sqrt():.3f} |"
          for trial, channel, i, pb, tw in (("speed steps", "forward m/s", 0, speed_pb, speed_tw),
                                            ("turns", "forward m/s", 0, turn_pb, turn_tw),
                                            ("turns", "lateral m/s", 1, turn_pb, turn_tw),
                                            ("turns", "yaw rate rad/s", 2, turn_pb, turn_tw))),
        "",
        "Per block (mean over the block's 15 steps; PyBullet / twin):",
        "",
        "| trial | command (v, omega) | forward m/s | yaw rate rad/s |",
        "|---|---|---|---|",
    ]
    for trial, schedule, pb, tw in (("speed", SPEED_SCHEDULE, speed_pb, speed_tw), ("turns", TURN_SCHEDULE, turn_pb,
                                                                                     turn_tw)):
        k = 0
        for n, v, w in schedule:
            a, b = pb[k:k + n].mean(0), tw[k:k + n].mean(0)
            lines.append(f"| {trial} | ({v}, {w}) | {a[0]:.3f} / {b[0]:.3f} | {a[2]:.3f} / {b[2]:.3f} |")
            k += n
    lines.append("")
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
