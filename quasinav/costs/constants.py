"""Every physical and cost constant of QuasiNav in one place, each with its source or marked as our estimate.

The Hydra configs override these dataclasses field by field; nothing else hard-codes a constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["RobotConstants", "EnergyConfig", "SafetyConfig", "ScenarioCostConfig"]


@dataclass(frozen=True)
class RobotConstants:
    """Clearpath Husky A200 as modelled in PyBullet (``husky/husky.urdf``)."""

    mass: float = 50.0  # kg
    wheel_radius: float = 0.17775  # m (the pybullet_data URDF)
    track: float = 0.571  # m, wheel centre to wheel centre across
    wheelbase: float = 0.512  # m
    width: float = 0.670  # m, overall (Clearpath's A200 datasheet); planners keep half of it clear of obstacles
    v_max: float = 1.0  # m/s
    omega_max: float = 2.0  # rad/s
    a_max: float = 3.0  # m/s^2
    alpha_max: float = 6.0  # rad/s^2


@dataclass(frozen=True)
class EnergyConfig:
    """P(t) = P_base + P_motion(v, a) + P_terrain(Crr/mu, slope, turning); no regeneration.

    P_base 60 W is the hotel load implied by the Husky's 8 h standby on 480 Wh (an estimate);
    eta 0.75 drivetrain efficiency and k_v are engineering estimates (no Husky drivetrain data is published).
    """

    p_base: float = 60.0  # W
    eta: float = 0.75
    k_v: float = 5.0  # W / (m/s)^2, copper and iron losses
    g: float = 9.81
    nominal_speed: float = 0.8  # m/s, the speed the oracle assumes


@dataclass(frozen=True)
class SafetyConfig:
    """Unsafe (a constraint violation) and failure (episode ends) thresholds, in degrees / metres / seconds."""

    unsafe_slope_deg: float = 25.0
    unsafe_pitch_deg: float = 25.0
    unsafe_roll_deg: float = 20.0
    fail_pitch_deg: float = 35.0
    fail_roll_deg: float = 40.0
    stuck_distance: float = 0.05  # m of progress ...
    stuck_time: float = 5.0  # ... within this many seconds

    @property
    def unsafe_slope(self) -> float:
        return math.radians(self.unsafe_slope_deg)


@dataclass(frozen=True)
class ScenarioCostConfig:
    """Weights of the paper's scenario costs and rewards (equations for C_energy, C_hill, C_terrain).

    The paper gives no values; these are ours. ``kappa_up > kappa_down`` is enforced.
    """

    alpha_energy: float = 1e-2  # reward weight on C_energy (per J-like unit)
    lambda_time: float = 0.1  # reward weight on dt (per s)
    beta_slope: float = 1.0  # 1/m, in C_energy = dd/cos(theta) * f * (1 + beta_slope * dz)
    alpha_hill: float = 1.0
    kappa_up: float = 10.0
    kappa_down: float = 2.0
    lambda_safety: float = 1.0
    beta_direction: float = 1.0  # 1/m, in C_terrain = dd / v(s) * (1 + beta_direction * dz)
    kappa_direction: float = 1.0  # f_direction = 1 + kappa_direction * max(0, -cos(psi - phi))
    lambda_friction: float = 0.05
    # the methodology section's three asymmetric costs
    alpha_slope: float = 10.0  # uphill weight (alpha > beta)
    beta_slope_down: float = 2.0
    lambda_surface: float = 1.0

    def __post_init__(self):
        if not self.kappa_up > self.kappa_down >= 0:
            raise ValueError(f"need kappa_up > kappa_down >= 0, got {self.kappa_up} and {self.kappa_down}")
        if not self.alpha_slope > self.beta_slope_down >= 0:
            raise ValueError(f"need alpha_slope > beta_slope_down >= 0, got {self.alpha_slope}, {self.beta_slope_down}")
        for name in ("alpha_energy", "lambda_time", "alpha_hill", "lambda_safety", "kappa_direction",
                     "lambda_friction", "lambda_surface", "beta_slope", "beta_direction"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
