"""Compose and validate configs in-process (tests, notebooks), and the config a CLI job runs with.

:func:`compose_config` composes ``conf/<name>.yaml`` with overrides and validates it. The CLIs add one rule
each on top (:func:`job_config`, :func:`compose_job_config` in-process): ``quasinav-train resume=<run>``
continues from the run's own ``config.yaml`` with only the resume-insensitive overrides given
(:data:`RESUME_INSENSITIVE`; any other is refused by name), and ``quasinav-eval run_dir=<run>`` starts from
the run's ``config.yaml``, its ``eval`` settings included, with the ``eval.*`` overrides given on top.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf, open_dict

from quasinav.config.paths import config_dir
from quasinav.config.schema import EvalRunConfig, TrainConfig, register_configs, validate

__all__ = ["RESUME_INSENSITIVE", "compose_config", "compose_job_config", "job_config", "resolve_job_config",
           "run_config", "overridden_keys", "flatten"]

# top-level config keys that may differ between a run and its resumption
RESUME_INSENSITIVE = ("resume", "iterations", "checkpoint_every", "logger", "eval", "threads")


def resolve_job_config(cfg: DictConfig) -> DictConfig:
    """Resolve every interpolation (``${hydra:...}`` included), drop the ``hydra`` node and validate."""
    job = cfg.copy()
    with open_dict(job):
        job.pop("hydra", None)
    resolved = OmegaConf.to_container(job, resolve=True, throw_on_missing=True)
    typed = OmegaConf.merge(OmegaConf.structured(OmegaConf.get_type(cfg)), resolved)
    validate(typed)
    return typed


def flatten(tree, prefix: str = "") -> dict[str, Any]:
    """Dotted keys to the leaves of a nested mapping (lists and empty mappings are leaves).

    >>> flatten({"algo": {"name": "cpo", "hidden": 64}, "tags": ["a"], "params": {}})
    {'algo.name': 'cpo', 'algo.hidden': 64, 'tags': ['a'], 'params': {}}
    """
    if OmegaConf.is_config(tree):
        tree = OmegaConf.to_container(tree, resolve=True, enum_to_str=True)
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def overridden_keys(overrides) -> list[str]:
    """The dotted config keys that command-line overrides set; Hydra's own (``hydra.*``, ``hydra/...``) left out.

    >>> overridden_keys(["iterations=4", "logger=wandb", "+eval.episodes=3", "hydra/launcher=local"])
    ['iterations', 'logger', 'eval.episodes']
    """
    parsed = OverridesParser.create().parse_overrides(list(overrides))
    return [o.key_or_group.replace("/", ".") for o in parsed if not o.is_hydra_override()]


def run_config(run_dir) -> DictConfig:
    """The typed config a training run was started with (``<run_dir>/config.yaml``)."""
    path = Path(run_dir) / "config.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a quasinav-train run directory?")
    return OmegaConf.merge(OmegaConf.structured(TrainConfig), OmegaConf.load(path))


def _with_values(base: DictConfig, source: DictConfig, keys) -> DictConfig:
    """``base`` with the value at each dotted key of ``keys`` taken from ``source``, validated."""
    out = base.copy()
    for key in keys:
        OmegaConf.update(out, key, OmegaConf.select(source, key), merge=False)
    validate(out)
    return out


def _resume_config(job: DictConfig, overrides) -> DictConfig:
    keys = overridden_keys(overrides)
    refused = sorted({k for k in keys if k.split(".")[0] not in RESUME_INSENSITIVE})
    if refused:
        raise ValueError(f"resume={job.resume} continues the run with its own config.yaml, so {', '.join(refused)} "
                         f"cannot be overridden (only {', '.join(RESUME_INSENSITIVE[1:])} can)")
    return _with_values(run_config(job.resume), job, ["resume", *keys])


def _eval_config(cfg: DictConfig, overrides) -> DictConfig:
    if OmegaConf.is_missing(cfg, "run_dir"):
        raise ValueError("run_dir is missing: name the quasinav-train run directory to evaluate, "
                         "e.g. run_dir=outputs/runs/hill/quasinav-full/seed0/<time>")
    job = resolve_job_config(cfg)
    keys = [k for k in overridden_keys(overrides) if k.split(".")[0] == "eval"]
    return _with_values(run_config(job.run_dir), job, keys)


def job_config(cfg: DictConfig, overrides) -> DictConfig:
    """The validated :class:`TrainConfig` a CLI job runs with, from its composed config and its overrides.

    ``quasinav-train``: ``cfg`` resolved, or with ``resume`` set the run's ``config.yaml`` with the
    resume-insensitive ``overrides`` applied (ValueError naming any other). ``quasinav-eval``: the config of
    the run at ``run_dir`` with the ``eval.*`` overrides applied. Needs Hydra's config set (as in a job).
    """
    if OmegaConf.get_type(cfg) is EvalRunConfig:
        return _eval_config(cfg, overrides)
    job = resolve_job_config(cfg)
    return _resume_config(job, overrides) if job.resume else job


@contextmanager
def _composed(config_name: str, overrides: list[str]):
    register_configs()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name, overrides=overrides, return_hydra_config=True)
        HydraConfig.instance().set_config(cfg)
        yield cfg


def compose_config(config_name: str = "train", overrides: list[str] | None = None) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with ``overrides``, resolve it and validate it.

    Example:
        >>> cfg = compose_config("train", ["ablation=no_tightening", "scenario=directional"])
        >>> cfg.tightening.kind.name, cfg.scenario.name.name, cfg.ablation
        ('none', 'directional', 'no_tightening')
    """
    with _composed(config_name, overrides or []) as cfg:
        return resolve_job_config(cfg)


def compose_job_config(config_name: str = "train", overrides: list[str] | None = None) -> DictConfig:
    """What the CLI ``quasinav-<config_name>`` would run with these overrides (see :func:`job_config`).

    Example:
        >>> compose_job_config("train", ["resume=outputs/runs/x", "seed=3"])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: resume=outputs/runs/x continues the run ..., so seed cannot be overridden (only iterations, ...)
    """
    with _composed(config_name, overrides or []) as cfg:
        return job_config(cfg, overrides or [])
