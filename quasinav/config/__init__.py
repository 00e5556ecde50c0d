"""Configuration schemas (Hydra structured configs)."""

from quasinav.config.schema import EvalRunConfig, TrainConfig, register_configs, validate

__all__ = ["EvalRunConfig", "TrainConfig", "register_configs", "validate"]
