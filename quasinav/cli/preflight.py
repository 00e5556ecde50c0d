"""Check a CLI's whole config before Hydra creates anything, so that a failed call leaves nothing behind.

Hydra creates a job's output directory, writes ``.hydra/`` and opens the job log there *before* it calls the
task function, so an error found in the task function leaves an empty run directory. :class:`Preflight` is
a Hydra callback (``hydra.callbacks`` in ``conf/train.yaml`` and ``conf/eval.yaml``) that runs the job's
own config function, :func:`quasinav.config.compose.job_config`, earlier: ``on_run_start`` gets the
composed config before ``run_job`` creates the directory, and ``on_multirun_start`` composes every job of a
basic-sweeper sweep, as the sweeper will, before the sweep directory exists. (Composition errors, a typo'd
key or an unknown option, fail inside Hydra before either.) Checking first, rather than deleting a
directory after a failure, never has to decide which directory is safe to remove: a resumed run's is not.

Hydra turns exceptions raised by callbacks into warnings, so a failed check exits through ``SystemExit``:
one paragraph on stderr, exit status 1. (An unexpected error here becomes such a warning, and the job then
fails in its task function, which computes the same config.)
"""

from __future__ import annotations

import importlib.util
from contextlib import contextmanager
from typing import NoReturn

import yaml
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf, open_dict, read_write
from omegaconf.errors import OmegaConfBaseException

from quasinav.config.compose import job_config

__all__ = ["Preflight", "require_launcher_plugin", "fail"]

BASIC_SWEEPER = f"{BasicSweeper.__module__}.{BasicSweeper.__name__}"
# our hydra/launcher options -> (the Hydra plugin they need, the extra that installs it)
LAUNCHER_PLUGINS = {"local": ("hydra_plugins.hydra_joblib_launcher", "quasinav[sweep]"),
                    "slurm": ("hydra_plugins.hydra_submitit_launcher", "quasinav[cluster]")}
CONFIG_ERRORS = (ValueError, KeyError, OSError, yaml.YAMLError, OmegaConfBaseException, HydraException)


def fail(app: str, message: str) -> NoReturn:
    """Exit with status 1 and ``message`` (one paragraph) on stderr.

    >>> fail("quasinav-eval", "run_dir is missing")
    Traceback (most recent call last):
    ...
    SystemExit: quasinav-eval: run_dir is missing
    (nothing was written; quasinav-eval --help lists the options)
    """
    raise SystemExit(f"{app}: {message}\n(nothing was written; {app} --help lists the options)")


def require_launcher_plugin(app: str, overrides) -> None:
    """Exit naming the ``pip install`` if an override ``hydra/launcher=<ours>`` needs a plugin that is missing.

    >>> require_launcher_plugin("quasinav-train", ["hydra/launcher=local", "seed=1"])  # joblib is installed
    """
    for arg in overrides:
        key, _, value = arg.lstrip("+~").partition("=")
        if key == "hydra/launcher" and value in LAUNCHER_PLUGINS:
            module, extra = LAUNCHER_PLUGINS[value]
            if importlib.util.find_spec(module) is None:
                fail(app, f'hydra/launcher={value} needs the Hydra plugin {module}: pip install "{extra}"')


@contextmanager
def _hydra_config(config: DictConfig):
    """Hydra's global config set to ``config`` (``${hydra:...}`` resolves against it), restored afterwards."""
    previous = HydraConfig.instance().cfg
    HydraConfig.instance().set_config(config)
    try:
        yield
    finally:
        HydraConfig.instance().cfg = previous


def _message(err: Exception) -> str:
    if isinstance(err, OmegaConfBaseException):  # the first line names the key; the rest is OmegaConf context
        return str(err).strip().splitlines()[0]
    return str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)


def _checked_job(config: DictConfig) -> str | None:
    """Check the job's config (``job_config``) and the checkpoint of the run it resumes or evaluates; return
    the run a ``quasinav-train`` job resumes (None for a new run and for ``quasinav-eval``)."""
    from quasinav.training.checkpoint import latest_checkpoint  # torch: only once the config is checked

    try:
        with _hydra_config(config):
            job = job_config(config, config.hydra.overrides.task)
        resumed = job.resume if "resume" in config else None
        source = config.run_dir if "run_dir" in config else resumed
        if source and not latest_checkpoint(source).is_file():
            raise FileNotFoundError(f"{source} holds no checkpoint ({latest_checkpoint(source)} does not exist)")
    except CONFIG_ERRORS as err:
        fail(config.hydra.help.app_name, _message(err))
    return resumed


def _sweep_jobs(config: DictConfig) -> list[DictConfig]:
    """Every job config of a basic-sweeper sweep, composed as the sweeper will (none for other sweepers)."""
    if OmegaConf.select(config, "hydra.sweeper._target_") != BASIC_SWEEPER:
        return []
    loader = GlobalHydra.instance().config_loader()
    params = [f"{k}={v}" for k, v in (config.hydra.sweeper.params or {}).items()]
    overrides = OverridesParser.create(config_loader=loader).parse_overrides(
        params + list(config.hydra.overrides.task))
    return [loader.load_sweep_config(config, list(job))
            for batch in BasicSweeper.split_arguments(overrides, None) for job in batch]


class Preflight(Callback):
    """Validate every job before Hydra creates its directory; a resumed run continues in its own directory."""

    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        sweep = OmegaConf.select(config, "hydra.runtime.choices.sweep")
        if sweep:
            fail(config.hydra.help.app_name, f"sweep={sweep} is a grid of runs: start it with -m")
        resumed = _checked_job(config)
        if resumed:  # continue in the run's own directory, keeping the .hydra/ of its start
            with read_write(config.hydra), open_dict(config.hydra):
                config.hydra.run.dir = resumed
                config.hydra.output_subdir = None

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        for job_cfg in _sweep_jobs(config):
            if _checked_job(job_cfg):
                fail(config.hydra.help.app_name, "resume continues one run: start it without -m")
