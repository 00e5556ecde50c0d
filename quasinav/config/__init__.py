"""Configuration schemas (Hydra structured configs)."""

from quasinav.config.schema import EvalRunConfig, TrainConfig, option, register_configs, validate

__all__ = ["EvalRunConfig", "TrainConfig", "option", "register_configs", "validate"]
