"""Kinematic Husky model of the torch twin: lagged, rate-limited (v, omega), friction-limited traction, tip check.

All functions are pure torch on ``(N,)`` tensors (any device). The constants live in :class:`TwinConstants`;
their defaults are fitted to the PyBullet Husky by ``scripts/calibrate_twin.py`` (see
``results/twin_calibration.md``).

Model, per control step ``dt`` (constants fitted to PyBullet by ``scripts/calibrate_twin.py``,
``results/twin_calibration.md``):

* speed and yaw rate follow the command through a first-order lag ``tau`` whose rate is capped
  (:func:`lag_step`);
* the tyres can push each body axis with at most ``traction_scale * mu * g * up_z`` (m/s^2), against the
  gravity component ``-g sin(pitch)`` (forward) and ``-g sin(roll)`` (left), so a slope steeper than
  ``atan(traction_scale * mu)`` cannot be climbed and the robot slides down (:func:`traction_accel`);
* attitude comes from the ground heights under the four wheel contact points (:func:`contact_attitude`);
  the robot tips over (and stays upside down) when that attitude passes the tip angles.

Example:
    >>> import torch
    >>> v, a = lag_step(torch.zeros(1), torch.ones(1), tau=0.1, rate_max=3.0, dt=0.1)
    >>> round(float(v), 3), round(float(a), 3)
    (0.3, 3.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

__all__ = ["TwinConstants", "lag_step", "traction_accel", "contact_attitude"]


@dataclass(frozen=True)
class TwinConstants:
    """The twin's dynamic constants.

    Defaults: fitted (or, for the outline, measured with rays) by ``scripts/calibrate_twin.py`` against
    ``HuskyTerrainEnv`` (PyBullet 3.2.7, 120 Hz, 40 N m) on 2026-12-12; the script's output, with the data
    behind each fit, is ``results/twin_calibration.md``.
    """

    tau_v: float = 0.0196  # s, speed lag
    accel_max: float = 26.6  # m/s^2, fitted on mu = 2 ground; on the soils (mu <= 0.7) traction binds first
    tau_omega: float = 0.203  # s, yaw-rate lag
    yaw_accel_max: float = 8.05  # rad/s^2
    traction_scale: float = 0.94  # mu_eff = traction_scale * mu(soil)
    tip_pitch_up_deg: float = 36.7  # nose up (tips backwards)
    tip_pitch_down_deg: float = 52.3  # nose down
    tip_roll_deg: float = 55.0  # sideways
    half_length: float = 0.504  # m, collision outline (chassis box) from the robot origin, for rock contact
    half_width: float = 0.344  # m (outer wheel faces)

    def __post_init__(self):
        for name in ("tau_v", "tau_omega"):
            if getattr(self, name) < 0:
                raise ValueError(f"twin constant {name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("accel_max", "yaw_accel_max", "traction_scale", "half_length", "half_width"):
            if not getattr(self, name) > 0:
                raise ValueError(f"twin constant {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("tip_pitch_up_deg", "tip_pitch_down_deg", "tip_roll_deg"):
            if not 0 < getattr(self, name) < 90:
                raise ValueError(f"twin constant {name} must lie in (0, 90), got {getattr(self, name)!r}")


def lag_step(value: torch.Tensor, command: torch.Tensor, tau: float, rate_max: float, dt: float):
    """One step of the exact first-order lag towards ``command``, rate-limited: ``(new value, rate)``.

    ``tau = 0`` follows the command as fast as ``rate_max`` allows.
    """
    target = command + (value - command) * (math.exp(-dt / tau) if tau > 0 else 0.0)
    rate = ((target - value) / dt).clamp(-rate_max, rate_max)
    return value + rate * dt, rate


def traction_accel(desired: torch.Tensor, gravity: torch.Tensor, grip: torch.Tensor) -> torch.Tensor:
    """Realised acceleration along one body axis: ``gravity`` plus the tyre force needed for ``desired``,
    capped at ``+-grip`` (all m/s^2)."""
    return gravity + torch.maximum(torch.minimum(desired - gravity, grip), -grip)


def contact_attitude(wheel_z: torch.Tensor, wheelbase: float, track: float):
    """``(z, pitch, roll, up_z)`` of a rigid body on the plane through its wheel contacts.

    ``wheel_z (N, 4)`` are the ground heights under the front-left, front-right, rear-left and rear-right
    wheels. The body's forward axis runs from the rear to the front axle mid-points, its up axis is normal
    to the forward and left (right-to-left) axle directions; ``pitch = asin(forward_z)`` and
    ``roll = asin(left_z)`` as in :mod:`quasinav.envs.base`, ``z`` is the mean contact height.

    >>> import torch
    >>> z, pitch, roll, up_z = contact_attitude(torch.tensor([[0.5, 0.5, 0.0, 0.0]]), 0.5, 0.5)
    >>> round(math.degrees(float(pitch)), 3), round(float(roll), 3)
    (45.0, 0.0)
    """
    fl, fr, rl, rr = wheel_z.unbind(-1)
    dz_forward = (fl + fr - rl - rr) / 2
    dz_left = (fl + rl - fr - rr) / 2
    # up = (wheelbase, 0, dz_forward) x (0, track, dz_left), in the heading-aligned horizontal frame
    up_x, up_y, up_n = -dz_forward * track, -wheelbase * dz_left, wheelbase * track
    up_norm = torch.sqrt(up_x**2 + up_y**2 + up_n**2)
    forward_norm = torch.sqrt(dz_forward**2 + wheelbase**2)
    pitch = torch.atan2(dz_forward, torch.full_like(dz_forward, wheelbase))
    left_z = (-up_y * wheelbase / (up_norm * forward_norm)).clamp(-1.0, 1.0)  # z of up x forward
    return wheel_z.mean(-1), pitch, torch.asin(left_z), up_n / up_norm
