"""The analytic energy model P(t) = P_base + P_motion + P_terrain (the paper's decomposition; the
terms and their constants are ours, with sources or "estimate" in :mod:`quasinav.costs.constants`).

One implementation, three callers: the PyBullet env (on realised motion), the torch twin and the oracle
planner (edge weights). Inputs may be numpy arrays or torch tensors; the result has the same type.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from quasinav.costs._arrays import check_finite, check_nonnegative, relu, xp
from quasinav.costs.constants import EnergyConfig, RobotConstants

__all__ = ["EnergyModel"]


@dataclass(frozen=True)
class EnergyModel:
    """Electrical power and energy of the Husky, without regeneration.

    ``P = P_base + [max(0, m a v)/eta + k_v v^2] + [max(0, m g (Crr cos(theta) + sin(theta)) v)/eta
    + mu m g (L/2) |omega| / eta]`` with ``theta`` the signed pitch along the motion (uphill > 0), ``L``
    the wheelbase (skid-steer scrub torque) and ``v >= 0`` the speed.

    Example:
        >>> model = EnergyModel()
        >>> round(float(model.power(speed=1.0, accel=0.0, omega=0.0, pitch=0.0, crr=0.08, mu=0.45)), 1)
        117.3
    """

    config: EnergyConfig = field(default_factory=EnergyConfig)
    robot: RobotConstants = field(default_factory=RobotConstants)
    validate: bool = True

    def power(self, speed, accel, omega, pitch, crr, mu):
        """Instantaneous electrical power in W (>= P_base): the sum of :meth:`power_terms`."""
        terms = self.power_terms(speed, accel, omega, pitch, crr, mu)
        return terms["base"] + (terms["acceleration"] + terms["speed_losses"]) + terms["terrain"] + terms["turning"]

    def power_terms(self, speed, accel, omega, pitch, crr, mu) -> dict:
        """The power's terms in W: ``base`` (P_base), ``acceleration`` and ``speed_losses`` (P_motion), ``terrain``
        (rolling resistance and climbing) and ``turning`` (skid-steer scrub), the latter two P_terrain; ``base``
        is the constant P_base."""
        if self.validate:
            check_nonnegative("speed", speed)
            check_nonnegative("crr", crr)
            check_nonnegative("mu", mu)
            check_finite("accel", accel)
            check_finite("omega", omega)
            check_finite("pitch", pitch)
        c, m = self.config, self.robot.mass
        ns = xp(pitch)
        return dict(base=c.p_base, acceleration=relu(m * accel * speed) / c.eta,
                    speed_losses=c.k_v * speed**2,
                    terrain=relu(m * c.g * (crr * ns.cos(pitch) + ns.sin(pitch)) * speed) / c.eta,
                    turning=mu * m * c.g * (self.robot.wheelbase / 2) * abs(omega) / c.eta)

    def step_energy(self, speed, accel, omega, pitch, crr, mu, dt):
        """Energy in J of one step of duration ``dt`` at constant power."""
        if self.validate:
            check_nonnegative("dt", dt)
        return self.power(speed, accel, omega, pitch, crr, mu) * dt

    def segment_energy(self, horizontal, dz, crr, speed=None):
        """Energy in J of driving a straight segment at constant ``speed`` (default: the nominal speed).

        ``horizontal`` is the segment's horizontal length and ``dz`` its rise (m). Integrating
        :meth:`power` along a constant-slope segment gives exactly
        ``(P_base + k_v v^2) * l / v + max(0, m g (Crr * horizontal + dz)) / eta`` with ``l`` the 3-D length.
        """
        c, m = self.config, self.robot.mass
        speed = c.nominal_speed if speed is None else speed
        if self.validate:
            check_nonnegative("horizontal", horizontal)
            check_nonnegative("crr", crr)
            check_finite("dz", dz)
            if not speed > 0:
                raise ValueError(f"speed must be > 0, got {speed}")
        length = (horizontal**2 + dz**2) ** 0.5
        return (c.p_base + c.k_v * speed**2) * length / speed + relu(m * c.g * (crr * horizontal + dz)) / c.eta
