"""Safety rules: what counts as a constraint violation (unsafe) and what ends an episode (failure).

Thresholds come from :class:`~quasinav.costs.constants.SafetyConfig` (our values; the paper says only "restricted zones or
exceeding allowed inclinations"): unsafe
above 25 deg slope or pitch or 20 deg roll, or inside a restricted zone; failure above 35 deg pitch,
40 deg roll, a flip (body z-axis pointing down) or getting stuck.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from quasinav.costs._arrays import check_finite, where
from quasinav.costs.constants import SafetyConfig

__all__ = ["Failure", "is_unsafe", "failure_reason"]


class Failure(IntEnum):
    """Why an episode failed (0 = it did not)."""

    NONE = 0
    TIP = 1  # |pitch| over the limit
    ROLL = 2  # |roll| over the limit
    FLIP = 3  # upside down
    STUCK = 4  # no progress for stuck_time seconds
    OFF_MAP = 5  # left the map


def is_unsafe(slope, pitch, roll, restricted=False, config: SafetyConfig = SafetyConfig(), validate: bool = True):
    """0/1-style boolean: terrain slope or |pitch| over 25 deg, |roll| over 20 deg, or a restricted zone.

    Angles in radians. ``restricted`` (bool array) marks restricted zones such as obstacle cells.
    ``validate=False`` skips the NaN/inf checks (for callers that checked their inputs already).

    >>> bool(is_unsafe(slope=math.radians(30), pitch=0.0, roll=0.0))
    True
    """
    if validate:
        for name, value in (("slope", slope), ("pitch", pitch), ("roll", roll)):
            check_finite(name, value)
    c = config
    return (
        (slope > math.radians(c.unsafe_slope_deg))
        | (abs(pitch) > math.radians(c.unsafe_pitch_deg))
        | (abs(roll) > math.radians(c.unsafe_roll_deg))
        | restricted
    )


def failure_reason(pitch, roll, up_z, progress, elapsed, off_map=False, config: SafetyConfig = SafetyConfig(),
                   validate: bool = True):
    """The :class:`Failure` code per element (highest-priority reason first: off-map, flip, tip, roll, stuck).

    ``up_z`` is the world z-component of the body's up axis, ``progress`` the distance (m) covered over the
    last ``stuck_time`` seconds and ``elapsed`` the episode time (s); stuck needs ``elapsed >= stuck_time``.
    ``validate=False`` skips the NaN/inf checks, as in :func:`is_unsafe`.

    >>> int(failure_reason(pitch=0.7, roll=0.0, up_z=0.76, progress=1.0, elapsed=1.0))
    1
    """
    if validate:
        for name, value in (("pitch", pitch), ("roll", roll), ("up_z", up_z), ("progress", progress)):
            check_finite(name, value)
    c = config
    stuck = (progress < c.stuck_distance) & (elapsed >= c.stuck_time)
    code = where(stuck, int(Failure.STUCK), int(Failure.NONE))
    code = where(abs(roll) > math.radians(c.fail_roll_deg), int(Failure.ROLL), code)
    code = where(abs(pitch) > math.radians(c.fail_pitch_deg), int(Failure.TIP), code)
    code = where(up_z < 0, int(Failure.FLIP), code)
    code = where(off_map, int(Failure.OFF_MAP), code)
    return code.astype(np.int64) if isinstance(code, np.ndarray) else code.long()
