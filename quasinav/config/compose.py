"""Compose and validate configs in-process (tests, notebooks), exactly as the CLIs do."""

from __future__ import annotations

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf, open_dict

from quasinav.config.paths import config_dir
from quasinav.config.schema import register_configs, validate

__all__ = ["compose_config", "resolve_job_config"]


def resolve_job_config(cfg: DictConfig) -> DictConfig:
    """Resolve every interpolation (``${hydra:...}`` included), drop the ``hydra`` node and validate."""
    job = cfg.copy()
    with open_dict(job):
        job.pop("hydra", None)
    resolved = OmegaConf.to_container(job, resolve=True, throw_on_missing=True)
    typed = OmegaConf.merge(OmegaConf.structured(OmegaConf.get_type(cfg)), resolved)
    validate(typed)
    return typed


def compose_config(config_name: str = "train", overrides: list[str] | None = None) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with ``overrides``, resolve it and validate it.

    Example:
        >>> cfg = compose_config("train", ["ablation=no_tightening", "scenario=directional"])
        >>> cfg.tightening.kind.name, cfg.scenario.name.name, cfg.ablation
        ('none', 'directional', 'no_tightening')
    """
    register_configs()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name, overrides=overrides or [], return_hydra_config=True)
        HydraConfig.instance().set_config(cfg)
        return resolve_job_config(cfg)
