"""The paper's per-step scenario costs and rewards, and the methodology section's asymmetric costs.

Every cost here is >= 0 and finite; NaN/inf inputs and negative distances, times or speeds raise a
ValueError naming the input. Inputs may be numpy arrays or torch tensors.

Our readings of what the paper leaves open:

* ``f_terrain(s)`` ("the terrain friction coefficient") is the soil's resistance factor
  ``Crr(s) / crr_ref``: it is rolling resistance, not tyre grip, that costs energy.
* The slope factors ``(1 + beta * dz)`` are clipped at 0, so a steep descent costs nothing rather than
  a negative amount (Dijkstra and quasimetrics need non-negative costs).
* ``theta`` in ``C_energy`` is the pitch along the motion, so ``dd / cos(theta)`` is the 3-D length.
* ``f_direction = 1 + kappa * max(0, -cos(psi - phi))`` with ``phi`` the terrain's grain direction: moving
  along the grain is free, against it costs up to ``1 + kappa`` times more (our form: the paper leaves f_direction unspecified).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from quasinav.costs._arrays import check_finite, check_nonnegative, relu, where, xp
from quasinav.costs.constants import ScenarioCostConfig

__all__ = [
    "SCENARIO_KINDS",
    "Transition",
    "ScenarioCosts",
]

SCENARIO_KINDS = ("undulating", "hill", "directional")
CRR_REF = 0.07  # grass: f_terrain = 1 on grass


@dataclass
class Transition:
    """What one step (or one planner edge) did, as arrays of a common shape.

    ``dd`` horizontal distance (m), ``dz`` rise (m), ``crr`` the soil's rolling resistance, ``v_soil`` the
    soil's nominal speed (m/s), ``heading`` the motion direction and ``phi`` the grain direction (rad),
    ``dt`` the duration (s) and ``unsafe`` the 0/1 safety indicator.
    """

    dd: object
    dz: object
    crr: object
    v_soil: object
    heading: object = 0.0
    phi: object = 0.0
    dt: object = 0.0
    unsafe: object = 0.0

    def validate(self) -> None:
        for name in ("dd", "crr", "v_soil", "dt", "unsafe"):
            check_nonnegative(name, getattr(self, name))
        for name in ("dz", "heading", "phi"):
            check_finite(name, getattr(self, name))
        if (self.v_soil <= 0).any():
            raise ValueError("v_soil must be > 0")


@dataclass(frozen=True)
class ScenarioCosts:
    """Per-step cost and reward of each scenario, from one config.

    Example:
        >>> import numpy as np
        >>> costs = ScenarioCosts()
        >>> up = Transition(dd=np.array(1.0), dz=np.array(0.2), crr=np.array(0.07), v_soil=np.array(0.8))
        >>> down = Transition(dd=np.array(1.0), dz=np.array(-0.2), crr=np.array(0.07), v_soil=np.array(0.8))
        >>> bool(costs.hill_cost(up) > costs.hill_cost(down))
        True
    """

    config: ScenarioCostConfig = field(default_factory=ScenarioCostConfig)

    # ---------------------------------------------------------------- shared factors
    @staticmethod
    def terrain_factor(crr):
        """f_terrain(s) = Crr(s) / Crr(grass)."""
        return crr / CRR_REF

    def direction_factor(self, heading, phi):
        """f_direction(s, a) = 1 + kappa * max(0, -cos(heading - phi))."""
        return 1 + self.config.kappa_direction * relu(-xp(heading).cos(heading - phi))

    # ---------------------------------------------------------------- the paper's scenario costs
    def energy_cost(self, t: Transition):
        """C_energy = dd / cos(theta) * f_terrain * (1 + beta_slope * dz)  (scenario 1)."""
        length = (t.dd**2 + t.dz**2) ** 0.5
        return length * self.terrain_factor(t.crr) * relu(1 + self.config.beta_slope * t.dz)

    def hill_cost(self, t: Transition):
        """C_hill = kappa_up * dz * f_terrain uphill, kappa_down * |dz| * f_terrain downhill  (scenario 2)."""
        c = self.config
        kappa = where(t.dz > 0, c.kappa_up, c.kappa_down)
        return kappa * abs(t.dz) * self.terrain_factor(t.crr)

    def terrain_cost(self, t: Transition):
        """C_terrain = dd / v(s) * (1 + beta_direction * dz)  (scenario 3, before f_direction)."""
        return t.dd / t.v_soil * relu(1 + self.config.beta_direction * t.dz)

    # ---------------------------------------------------------------- the methodology section's costs
    def slope_asymmetry_cost(self, dz):
        """alpha * |dz| uphill, beta * |dz| downhill, alpha > beta."""
        check_finite("dz", dz)
        c = self.config
        return relu(dz) * c.alpha_slope + relu(-dz) * c.beta_slope_down

    def surface_friction_cost(self, crr):
        """C_terrain(s) = lambda * f_terrain(s)."""
        check_nonnegative("crr", crr)
        return self.config.lambda_surface * self.terrain_factor(crr)

    @staticmethod
    def distance_asymmetry_cost(distance, weight):
        """C(s, s') = d(s, s') * g(s, s') with a non-negative direction-dependent weight g."""
        check_nonnegative("distance", distance)
        check_nonnegative("weight", weight)
        return distance * weight

    # ---------------------------------------------------------------- per-scenario cost and reward
    def cost(self, kind: str, t: Transition, validate: bool = True):
        """The non-negative traversal cost of scenario ``kind`` (the env's ``cost`` key)."""
        if validate:
            t.validate()
        if kind == "undulating":
            return self.energy_cost(t)
        if kind == "hill":
            return self.hill_cost(t)
        if kind == "directional":
            return self.terrain_cost(t) * self.direction_factor(t.heading, t.phi)
        raise ValueError(f"unknown scenario kind {kind!r}; expected one of {SCENARIO_KINDS}")

    def reward(self, kind: str, t: Transition, validate: bool = True, cost=None):
        """The paper's reward of scenario ``kind`` (equations for r in scenarios 1-3); ``cost``: :meth:`cost` of
        ``t`` if the caller has it already."""
        c = self.config
        cost = self.cost(kind, t, validate) if cost is None else cost
        if kind == "undulating":
            return -(c.alpha_energy * cost + c.lambda_time * t.dt)
        if kind == "hill":
            return -(c.alpha_hill * cost + c.lambda_safety * t.unsafe)
        return -(cost + c.lambda_friction * self.terrain_factor(t.crr))
