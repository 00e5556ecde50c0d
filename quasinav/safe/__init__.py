"""Safe-RL machinery: CPO step, dual solver, constraint tighteners.

Example:
    >>> from quasinav.safe import solve_cpo_dual
    >>> solve_cpo_dual(q=1.0, r=0.0, s=1.0, c=-1.0, target_kl=0.01).case  # whole trust region feasible
    3
"""

from .cg import CGInfo, conjugate_gradient, flat_grad, make_fvp
from .dual import DIRECTIONS, CPODual, StepCoefficients, constraint_active, solve_cpo_dual, step_coefficients
from .lagrange import LagrangeMultiplier, PIDLagrangeMultiplier
from .violation_stats import ViolationStats, episode_violation_stats
from .step import CPOStep, CPOStepInfo
from .tightening import (
    ConstraintTightener,
    FixedTightening,
    IntegralTightening,
    NoTightening,
    TIGHTENERS,
    PITightening,
    Tightening,
    UCBTightening,
    make_tightener,
)

__all__ = [
    "CGInfo",
    "conjugate_gradient",
    "flat_grad",
    "make_fvp",
    "DIRECTIONS",
    "CPODual",
    "constraint_active",
    "StepCoefficients",
    "solve_cpo_dual",
    "step_coefficients",
    "LagrangeMultiplier",
    "PIDLagrangeMultiplier",
    "ViolationStats",
    "episode_violation_stats",
    "CPOStep",
    "CPOStepInfo",
    "ConstraintTightener",
    "FixedTightening",
    "IntegralTightening",
    "NoTightening",
    "PITightening",
    "Tightening",
    "UCBTightening",
    "make_tightener",
    "TIGHTENERS",
]
