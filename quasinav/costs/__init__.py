"""Energy model, the paper's scenario costs and rewards, and the safety rules."""

from quasinav.costs.constants import EnergyConfig, RobotConstants, SafetyConfig, ScenarioCostConfig
from quasinav.costs.energy import EnergyModel
from quasinav.costs.safety import Failure, failure_reason, is_unsafe
from quasinav.costs.scenario_costs import SCENARIO_KINDS, ScenarioCosts, Transition

__all__ = [
    "EnergyConfig",
    "RobotConstants",
    "SafetyConfig",
    "ScenarioCostConfig",
    "EnergyModel",
    "Failure",
    "failure_reason",
    "is_unsafe",
    "SCENARIO_KINDS",
    "ScenarioCosts",
    "Transition",
]
