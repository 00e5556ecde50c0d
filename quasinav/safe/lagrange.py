"""Lagrange-multiplier controllers for PPO-Lagrangian: plain dual ascent and PID (Stooke et al. 2020).

Both take the constraint gap ``c_k = J_C - d`` (per-step rate units in QuasiNav, possibly
tightened) once per batch and keep ``value >= 0``. Gains are in multiplier units per unit gap.

Example:
    >>> m = LagrangeMultiplier(lr=2.0)
    >>> m.update(0.05), m.update(-0.5)
    (0.1, 0.0)
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

__all__ = ["LagrangeMultiplier", "PIDLagrangeMultiplier"]


def _check_nonneg(**values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


class LagrangeMultiplier:
    """Projected dual ascent ``lam <- clip(lam + lr * c, 0, max_value)``."""

    def __init__(self, lr: float = 1.0, init: float = 0.0, max_value: float = 100.0):
        _check_nonneg(lr=lr, init=init, max_value=max_value)
        self.lr, self.max_value = float(lr), float(max_value)
        self.value = min(float(init), self.max_value)

    def update(self, gap: float) -> float:
        if not math.isfinite(gap):
            raise ValueError(f"gap must be finite, got {gap!r}")
        self.value = min(max(self.value + self.lr * gap, 0.0), self.max_value)
        return self.value

    def state_dict(self) -> dict[str, Any]:
        return {"value": self.value}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.value = float(state["value"])


class PIDLagrangeMultiplier:
    """PID multiplier: ``lam = clip(kp * P + I + kd * D, 0, max_value)``.

    ``I <- max(0, I + ki c)``, ``P`` an EMA of ``c`` (factor ``alpha_p``) and ``D = max(0,
    E_t - E_{t - delay})`` with ``E`` an EMA of ``c`` (factor ``alpha_d``), as in omnisafe's CPPOPID.

    Example:
        >>> m = PIDLagrangeMultiplier(kp=0.0, ki=1.0, kd=0.0)
        >>> m.update(0.1), m.update(0.1), m.update(-0.3)
        (0.1, 0.2, 0.0)
    """

    def __init__(
        self,
        kp: float = 0.5,
        ki: float = 1.0,
        kd: float = 0.5,
        *,
        alpha_p: float = 0.95,
        alpha_d: float = 0.95,
        delay: int = 10,
        max_value: float = 100.0,
    ):
        _check_nonneg(kp=kp, ki=ki, kd=kd, max_value=max_value)
        for name, a in (("alpha_p", alpha_p), ("alpha_d", alpha_d)):
            if not 0 <= a < 1:
                raise ValueError(f"{name} must be in [0, 1), got {a!r}")
        if int(delay) < 1:
            raise ValueError(f"delay must be >= 1, got {delay!r}")
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.alpha_p, self.alpha_d, self.delay, self.max_value = alpha_p, alpha_d, int(delay), float(max_value)
        self.integral = self.proportional = self.derivative_ema = 0.0
        self.history: deque[float] = deque([0.0], maxlen=self.delay)
        self.value = 0.0

    def update(self, gap: float) -> float:
        if not math.isfinite(gap):
            raise ValueError(f"gap must be finite, got {gap!r}")
        self.integral = max(0.0, self.integral + self.ki * gap)
        self.proportional = self.alpha_p * self.proportional + (1 - self.alpha_p) * gap
        self.derivative_ema = self.alpha_d * self.derivative_ema + (1 - self.alpha_d) * gap
        derivative = max(0.0, self.derivative_ema - self.history[0])
        self.history.append(self.derivative_ema)
        raw = self.kp * self.proportional + self.integral + self.kd * derivative
        self.value = min(max(raw, 0.0), self.max_value)
        return self.value

    def state_dict(self) -> dict[str, Any]:
        return {
            "integral": self.integral,
            "proportional": self.proportional,
            "derivative_ema": self.derivative_ema,
            "history": list(self.history),
            "value": self.value,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for key in ("integral", "proportional", "derivative_ema", "value"):
            setattr(self, key, float(state[key]))
        self.history = deque(state["history"], maxlen=self.delay)
