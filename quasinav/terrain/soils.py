"""Soil classes with rolling resistance and tyre-ground friction.

Sources:

* asphalt Crr 0.015 (Carvill 1993, new-to-worn 0.01-0.02), lateral mu 0.7 (Noon 1994, dry 0.65-0.75);
* gravel Crr 0.04 (Carvill / Moyer, loose gravel), mu 0.55 -- **mu is an estimate**;
* grass Crr 0.07 -- **estimate** (common 0.05-0.10, unverified), mu 0.45 (dry; wet grass 0.2, Noon 1994);
* sand Crr 0.15 (Carvill, 0.10-0.20), mu 0.40 -- **mu is an estimate**;
* mud Crr 0.22 -- **estimate** (0.10-0.30, unverified), mu 0.25 -- **estimate**.

``nominal_speed`` is the speed a planner assumes on that soil (m/s); it is the ``v(s)`` of the paper's
directional cost and is a design choice, not a measurement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Soil", "SOILS", "SOIL_NAMES", "soil_index", "soil_table"]


@dataclass(frozen=True)
class Soil:
    """One terrain class: name, rolling-resistance coefficient, lateral friction, nominal speed."""

    name: str
    crr: float
    mu: float
    nominal_speed: float


SOILS: tuple[Soil, ...] = (
    Soil("asphalt", crr=0.015, mu=0.70, nominal_speed=1.0),
    Soil("gravel", crr=0.04, mu=0.55, nominal_speed=0.9),
    Soil("grass", crr=0.07, mu=0.45, nominal_speed=0.8),
    Soil("sand", crr=0.15, mu=0.40, nominal_speed=0.6),
    Soil("mud", crr=0.22, mu=0.25, nominal_speed=0.4),
)
SOIL_NAMES: tuple[str, ...] = tuple(s.name for s in SOILS)


def soil_index(name: str) -> int:
    """Index of a soil class by name.

    >>> soil_index("grass")
    2
    """
    try:
        return SOIL_NAMES.index(name)
    except ValueError:
        raise ValueError(f"unknown soil {name!r}; expected one of {SOIL_NAMES}") from None


def soil_table(field: str) -> np.ndarray:
    """Per-class values of ``field`` ("crr", "mu" or "nominal_speed") as a float32 lookup table.

    >>> soil_table("mu")[soil_index("mud")]
    np.float32(0.25)
    """
    if field not in ("crr", "mu", "nominal_speed"):
        raise ValueError(f"unknown soil field {field!r}; expected 'crr', 'mu' or 'nominal_speed'")
    return np.array([getattr(s, field) for s in SOILS], dtype=np.float32)
