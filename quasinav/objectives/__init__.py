"""Loss modules (TorchRL ``LossModule`` subclasses), one loss per file."""

from quasinav.objectives.cpo import CPOLoss
from quasinav.objectives.ppo_lagrangian import PPOLagrangianLoss
from quasinav.objectives.quasimetric_contrastive import QuasimetricContrastiveLoss
from quasinav.objectives.quasimetric_cost import QuasimetricCostLoss
from quasinav.objectives.reinforce import ReinforceLoss
from quasinav.objectives.segment_cost import SegmentCostLoss

__all__ = ["CPOLoss", "PPOLagrangianLoss", "QuasimetricContrastiveLoss", "QuasimetricCostLoss", "ReinforceLoss",
           "SegmentCostLoss"]
