"""The CPO dual in closed form and the TRPO/PCPO/CPO step coefficients.

Maximisation convention (Achiam et al., 2017, Theorem 2 and Appendix 10.2): with ``g`` the reward-*ascent*
gradient, ``b`` the cost gradient, ``H`` the Fisher matrix and

    q = g^T H^-1 g,   r = g^T H^-1 b,   s = b^T H^-1 b,

the linearised problem ``max_x g^T x  s.t.  c + b^T x <= 0,  0.5 x^T H x <= target_kl`` has the
step ``x = (1/lam) H^-1 (g - nu b)`` (cases 1-4) or ``x = -sqrt(2 target_kl / s) H^-1 b``
(case 0, infeasible recovery). Everything here is plain Python float64.

Example:
    >>> d = solve_cpo_dual(q=1.0, r=0.5**0.5, s=1.0, c=0.05, target_kl=0.01)
    >>> d.case, round(d.lam, 5), round(d.nu, 5)
    (1, 5.34522, 0.97437)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CPODual", "StepCoefficients", "solve_cpo_dual", "step_coefficients", "DIRECTIONS", "constraint_active"]

DIRECTIONS = ("cpo", "trpo", "pcpo")
SKIP = -1  # case: constraint violated but the batch has no cost-gradient information
_S_EPS = 1e-12  # s below this means b ~ 0
_LAM_EPS = 1e-12  # floor on lambda candidates (f -> -inf at 0 when A > 0 or q > 0)
_LAM_MAX = 1e12  # cap on lambda_a when B == 0 (boundary touches the trust region)


def constraint_active(case: int, nu: float) -> bool:
    """Whether the constraint shaped CPO's step: a recovery step (case 0), a skipped step (-1: violated with no
    cost gradient), or a step whose constraint multiplier ``nu`` is positive. Where the constraint merely cuts
    the trust region (cases 1, 2) with ``nu = 0``, the plain TRPO step already satisfies it and CPO takes that
    step, as in cases 3 and 4 (the whole trust region feasible).

    >>> constraint_active(3, 0.0), constraint_active(2, 0.0), constraint_active(1, 0.4), constraint_active(0, 0.1)
    (False, False, True, True)
    """
    return int(case) in (0, SKIP) or nu > 0


@dataclass(frozen=True)
class CPODual:
    """Solution of the CPO dual.

    ``case`` is 0-4 as in reference table 1.4, or -1 (skip the actor step: ``c >= 0`` and ``b ~ 0``).
    In case 0 ``lam`` is 0 and ``nu = sqrt(2 target_kl / s)`` is the recovery step length along
    ``-H^-1 b``; in case -1 both are 0. ``A = q - r^2/s`` (clamped at 0) and ``B = 2 target_kl - c^2/s``.
    """

    case: int
    lam: float
    nu: float
    A: float
    B: float


@dataclass(frozen=True)
class StepCoefficients:
    """A step ``x = coef_g * H^-1 g - coef_b * H^-1 b`` plus the dual it came from."""

    coef_g: float
    coef_b: float
    dual: CPODual


def _check_target_kl(target_kl: float) -> float:
    target_kl = float(target_kl)
    if not (math.isfinite(target_kl) and target_kl > 0):
        raise ValueError(f"target_kl must be a finite positive number, got {target_kl!r}")
    return target_kl


def _proj(x: float, lo: float, hi: float) -> float:
    return max(lo, min(hi, x))


def solve_cpo_dual(q: float, r: float, s: float, c: float, target_kl: float) -> CPODual:
    """Solve the CPO dual ``max_{lam, nu >= 0} -(q - 2 nu r + nu^2 s)/(2 lam) + nu c - lam target_kl``.

    ``c == 0`` is treated as ``-1e-12`` (feasible) so that ``lam_mid = -r/c`` is defined.
    Non-finite inputs raise ``ValueError``; ``q`` and ``s`` are clamped at 0 (CG round-off).
    """
    delta = _check_target_kl(target_kl)
    q, r, s, c = (float(v) for v in (q, r, s, c))
    for name, v in (("q", q), ("r", r), ("s", s), ("c", c)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    q, s = max(q, 0.0), max(s, 0.0)
    if c == 0.0:
        c = -1e-12
    lam_trpo = max(math.sqrt(q / (2 * delta)), _LAM_EPS)
    if s <= _S_EPS:
        if c < 0:
            return CPODual(case=4, lam=lam_trpo, nu=0.0, A=q, B=2 * delta)
        return CPODual(case=SKIP, lam=0.0, nu=0.0, A=q, B=-math.inf)

    A = max(q - r * r / s, 0.0)
    B = 2 * delta - c * c / s
    if B < 0:
        if c < 0:
            return CPODual(case=3, lam=lam_trpo, nu=0.0, A=A, B=B)
        return CPODual(case=0, lam=0.0, nu=math.sqrt(2 * delta / s), A=A, B=B)

    lam_mid = -r / c
    if c < 0:  # Lambda_a = [0, lam_mid), Lambda_b = [lam_mid, inf)
        a_lo, a_hi = 0.0, lam_mid
        b_lo, b_hi = max(lam_mid, 0.0), math.inf
    else:  # Lambda_a = [lam_mid, inf), Lambda_b = [0, lam_mid]
        a_lo, a_hi = max(lam_mid, 0.0), math.inf
        b_lo, b_hi = 0.0, lam_mid
    candidates = []
    if a_hi > a_lo:
        lam_a = _proj(math.sqrt(A / B) if B > 0 else _LAM_MAX, a_lo, a_hi)
        lam_a = _proj(lam_a, _LAM_EPS, _LAM_MAX)
        candidates.append((-0.5 * (A / lam_a + B * lam_a) + r * c / s, lam_a))
    if b_hi >= b_lo:
        lam_b = _proj(_proj(math.sqrt(q / (2 * delta)), b_lo, b_hi), _LAM_EPS, _LAM_MAX)
        candidates.append((-0.5 * (q / lam_b + 2 * delta * lam_b), lam_b))
    # ties go to the a-piece (listed first); max() keeps the first maximum
    _, lam = max(candidates, key=lambda fc: fc[0])
    nu = max(lam * c + r, 0.0) / s
    return CPODual(case=2 if c < 0 else 1, lam=lam, nu=nu, A=A, B=B)


def step_coefficients(
    direction: str, q: float, r: float, s: float, c: float, target_kl: float
) -> StepCoefficients:
    """Coefficients of ``x = coef_g H^-1 g - coef_b H^-1 b`` for ``direction`` in ``DIRECTIONS``.

    - ``"cpo"``: the dual's step (case 0: pure recovery, case -1: zero step).
    - ``"trpo"``: ``sqrt(2 target_kl / q) H^-1 g``; the constraint is ignored.
    - ``"pcpo"``: the TRPO step projected (in the ``H`` norm) onto ``c + b^T x <= 0``
      (Yang et al. 2020), i.e. ``coef_b = max(0, (coef_g r + c) / s)``.

    Example:
        >>> step_coefficients("trpo", q=2.0, r=0.0, s=1.0, c=1.0, target_kl=0.01).coef_g
        0.1
    """
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
    dual = solve_cpo_dual(q, r, s, c, target_kl)
    q = max(float(q), 0.0)
    trpo_g = 0.0 if q <= 0 else math.sqrt(2 * float(target_kl) / q)
    if direction == "trpo":
        return StepCoefficients(coef_g=trpo_g, coef_b=0.0, dual=dual)
    if direction == "pcpo":
        s = max(float(s), 0.0)
        if dual.case == SKIP:
            return StepCoefficients(coef_g=0.0, coef_b=0.0, dual=dual)
        coef_b = 0.0 if s <= _S_EPS else max(0.0, (trpo_g * float(r) + float(c)) / s)
        return StepCoefficients(coef_g=trpo_g, coef_b=coef_b, dual=dual)
    if dual.case == SKIP:
        return StepCoefficients(coef_g=0.0, coef_b=0.0, dual=dual)
    if dual.case == 0:
        return StepCoefficients(coef_g=0.0, coef_b=dual.nu, dual=dual)
    return StepCoefficients(coef_g=1.0 / dual.lam, coef_b=dual.nu / dual.lam, dual=dual)
