"""Seed-level statistics for results tables: mean and a 95% Student-t confidence interval."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["mean_ci", "format_mean_ci", "format_interval"]


def mean_ci(values, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, half-width of the two-sided t-interval, and n over seeds (NaNs dropped).

    With a single seed the half-width is NaN: there is no interval to report.

    >>> m, h, n = mean_ci([1.0, 2.0, 3.0])
    >>> round(m, 3), round(h, 3), n
    (2.0, 2.484, 3)
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[~np.isnan(x)]
    n = len(x)
    if n == 0:
        return math.nan, math.nan, 0
    if n == 1:
        return float(x[0]), math.nan, 1
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * x.std(ddof=1) / math.sqrt(n)
    return float(x.mean()), float(half), n


def format_mean_ci(values, digits: int = 1) -> str:
    """``"mean ± half (n=k)"`` for a table cell.

    >>> format_mean_ci([90.0, 100.0])
    '95.0 ± 63.5 (n=2)'
    """
    m, h, n = mean_ci(values)
    if n == 0:
        return "n/a"
    if n == 1:
        return f"{m:.{digits}f} (n=1)"
    return f"{m:.{digits}f} ± {h:.{digits}f} (n={n})"


def format_interval(lo: float, hi: float, digits: int = 3) -> str:
    """``"[-0.120, +0.034]"``, signed; ``"n/a"`` when the interval is undefined (NaN: nothing to resample).

    >>> format_interval(-0.12, 0.0344), format_interval(float("nan"), float("nan"))
    ('[-0.120, +0.034]', 'n/a')
    """
    return "n/a" if math.isnan(lo) or math.isnan(hi) else f"[{lo:+.{digits}f}, {hi:+.{digits}f}]"
