"""Adaptive constraint tightening: the limit d_k = delta_v - m_k with a margin from the episodes' violation
statistics (a Student-t upper confidence bound, an integral of past excess, or both: "PI").

Each batch ``k`` the tightener turns the per-episode violation statistics into a margin ``m_k``,
the tightened limit ``d_k = delta_v - m_k`` and the CPO gap ``c_k = rho_k - d_k`` (per-step rate
units, no rescaling). The PI margin is

    m_k = clip(t_{n-1, 1-alpha} * s_k / sqrt(n_k) + mI_k, 0, m_max),
    mI_{k+1} = clip(mI_k + eta * (rho_k - delta_v), 0, m_max)

(the upper clip of the integral is anti-windup, as in Def. 2). ``UCBTightening`` is PI with
``eta = 0``, ``IntegralTightening`` PI without the UCB term, ``NoTightening`` ``m = 0`` and
``FixedTightening`` a constant margin.

Example:
    >>> import torch
    >>> from quasinav.safe.violation_stats import ViolationStats
    >>> st = ViolationStats(torch.zeros(20), rate_mean=0.05, rate_std=0.1, n_episodes=20, n_steps=2000)
    >>> t = PITightening(delta_v=0.1, eta=0.5)
    >>> round(t.update(st).margin, 4)  # 1.729 * 0.1 / sqrt(20), integral still 0
    0.0387
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from scipy.stats import t as student_t

from .violation_stats import ViolationStats

__all__ = [
    "Tightening",
    "ConstraintTightener",
    "NoTightening",
    "FixedTightening",
    "PITightening",
    "UCBTightening",
    "IntegralTightening",
    "make_tightener",
    "TIGHTENERS",
]


@dataclass(frozen=True)
class Tightening:
    """One batch's tightening: margin ``m_k``, limit ``d_k``, gap ``c_k`` and the margin's parts."""

    margin: float
    limit: float
    gap: float
    ucb: float = 0.0
    integral: float = 0.0
    saturated: bool = False


def _check_fraction(name: str, value: float, lo_open: bool = True) -> float:
    value = float(value)
    ok = math.isfinite(value) and (0 < value < 1 if lo_open else 0 <= value < 1)
    if not ok:
        interval = "(0, 1)" if lo_open else "[0, 1)"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return value


class ConstraintTightener:
    """Base class: no margin. Subclasses override :meth:`_margin` and the state hooks, and name the keyword
    arguments a config may set in ``config_keys`` (what :meth:`from_settings` passes on)."""

    config_keys: tuple[str, ...] = ()

    @classmethod
    def from_settings(cls, delta_v: float, settings) -> ConstraintTightener:
        """Build from a mapping (e.g. the ``tightening`` config node) holding at least :attr:`config_keys`."""
        return cls(delta_v, **{key: settings[key] for key in cls.config_keys})

    def __init__(self, delta_v: float):
        self.delta_v = _check_fraction("delta_v", delta_v)
        self.updates = 0
        self.saturations = 0

    def _margin(self, stats: ViolationStats) -> Tightening:
        return Tightening(margin=0.0, limit=self.delta_v, gap=stats.rate_mean - self.delta_v)

    def update(self, stats: ViolationStats) -> Tightening:
        """Margin, limit and gap for this batch; advances any internal state."""
        if not math.isfinite(stats.rate_mean):
            raise ValueError(f"rate_mean must be finite, got {stats.rate_mean!r}")
        out = self._margin(stats)
        self.updates += 1
        self.saturations += int(out.saturated)
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"updates": self.updates, "saturations": self.saturations}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        expected = set(self.state_dict())
        if set(state) != expected:
            raise ValueError(f"state keys {sorted(state)} do not match {sorted(expected)}")
        for key, value in state.items():
            setattr(self, key, value)


class NoTightening(ConstraintTightener):
    """``m_k = 0``: the ``no_tightening`` ablation."""


class FixedTightening(ConstraintTightener):
    """A constant margin (e.g. the time-average of a PI run's margin)."""

    config_keys = ("margin",)

    def __init__(self, delta_v: float, margin: float):
        super().__init__(delta_v)
        margin = float(margin)
        if not (math.isfinite(margin) and 0 <= margin < self.delta_v):
            raise ValueError(f"margin must be in [0, delta_v={self.delta_v}), got {margin!r}")
        self.margin = margin

    def _margin(self, stats: ViolationStats) -> Tightening:
        limit = self.delta_v - self.margin
        return Tightening(margin=self.margin, limit=limit, gap=stats.rate_mean - limit)


class PITightening(ConstraintTightener):
    """UCB + integral margin (module docstring), the default ``pi`` variant.

    Args:
        delta_v: tolerated per-step violation rate, in (0, 1).
        alpha: UCB level (Student-t quantile ``t_{n-1, 1-alpha}``); ``None`` drops the UCB term.
        eta: integral gain in rate units per update (>= 0; 0 drops the integral term).
        m_max: cap on the margin and on the integral, in [0, delta_v); default ``delta_v / 2``.
        n_min: with fewer episodes (and a UCB term) the margin is ``m_max``.
    """

    config_keys = ("alpha", "eta", "m_max")

    def __init__(
        self,
        delta_v: float,
        *,
        alpha: float | None = 0.05,
        eta: float = 0.5,
        m_max: float | None = None,
        n_min: int = 10,
    ):
        super().__init__(delta_v)
        self.alpha = None if alpha is None else _check_fraction("alpha", alpha)
        if not (math.isfinite(eta) and eta >= 0):
            raise ValueError(f"eta must be finite and >= 0, got {eta!r}")
        self.eta = float(eta)
        m_max = self.delta_v / 2 if m_max is None else float(m_max)
        if not (math.isfinite(m_max) and 0 <= m_max < self.delta_v):
            raise ValueError(f"m_max must be in [0, delta_v={self.delta_v}), got {m_max!r}")
        self.m_max = m_max
        if int(n_min) < 2:
            raise ValueError(f"n_min must be >= 2, got {n_min!r}")
        self.n_min = int(n_min)
        self.integral = 0.0

    def _ucb(self, stats: ViolationStats) -> float:
        if self.alpha is None:
            return 0.0
        if stats.n_episodes < self.n_min:
            return self.m_max
        quantile = float(student_t.ppf(1 - self.alpha, stats.n_episodes - 1))
        return quantile * stats.rate_std / math.sqrt(stats.n_episodes)

    def _margin(self, stats: ViolationStats) -> Tightening:
        ucb, integral = self._ucb(stats), self.integral
        raw = ucb + integral
        margin = min(max(raw, 0.0), self.m_max)
        self.integral = min(max(integral + self.eta * (stats.rate_mean - self.delta_v), 0.0), self.m_max)
        limit = self.delta_v - margin
        return Tightening(
            margin=margin,
            limit=limit,
            gap=stats.rate_mean - limit,
            ucb=ucb,
            integral=integral,
            saturated=raw >= self.m_max,
        )

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "integral": self.integral}


class UCBTightening(PITightening):
    """Statistical margin only (Def. 1): ``PITightening`` with ``eta = 0``."""

    config_keys = ("alpha", "m_max")

    def __init__(self, delta_v: float, *, alpha: float = 0.05, m_max: float | None = None, n_min: int = 10):
        super().__init__(delta_v, alpha=alpha, eta=0.0, m_max=m_max, n_min=n_min)


class IntegralTightening(PITightening):
    """Violation-feedback margin only (Def. 2): ``PITightening`` without the UCB term."""

    config_keys = ("eta", "m_max")

    def __init__(self, delta_v: float, *, eta: float = 0.5, m_max: float | None = None):
        super().__init__(delta_v, alpha=None, eta=eta, m_max=m_max)


# the registry from which the ``tightening`` config choices are derived
TIGHTENERS: dict[str, type[ConstraintTightener]] = {
    "none": NoTightening,
    "ucb": UCBTightening,
    "integral": IntegralTightening,
    "pi": PITightening,
    "fixed": FixedTightening,
}


def make_tightener(kind: str, delta_v: float, settings=None, **kwargs: Any) -> ConstraintTightener:
    """Build a tightener by name (a key of :data:`TIGHTENERS`), from keyword arguments or from a ``settings``
    mapping such as the ``tightening`` config node (only the class's :attr:`~ConstraintTightener.config_keys`
    are read from it).

    Example:
        >>> type(make_tightener("pi", 0.1)).__name__
        'PITightening'
        >>> make_tightener("fixed", 0.1, {"margin": 0.02, "alpha": 0.05}).margin
        0.02
    """
    if kind not in TIGHTENERS:
        raise ValueError(f"unknown tightening kind {kind!r}; expected one of {sorted(TIGHTENERS)}")
    cls = TIGHTENERS[kind]
    return cls.from_settings(delta_v, settings) if settings is not None else cls(delta_v, **kwargs)
