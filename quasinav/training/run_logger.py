"""One logger per training/eval job: ``metrics.csv`` in the run directory, plus wandb when asked.

wandb goes through torchrl's :class:`~torchrl.record.loggers.wandb.WandbLogger` with an explicit mode
(offline by default, from ``WANDB_MODE``), one run per job (``reinit="finish_previous"``), grouped and
tagged by the config. :meth:`RunLogger.finish` always closes the wandb run; use the logger as a context
manager so that happens on errors too.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from quasinav.config.schema import option

__all__ = ["RunLogger", "read_metrics"]


def read_metrics(path) -> dict[str, list[tuple[int, float]]]:
    """Read a ``metrics.csv`` back as ``{key: [(step, value), ...]}``."""
    series: dict[str, list[tuple[int, float]]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            series.setdefault(row["key"], []).append((int(row["step"]), float(row["value"])))
    return series


class RunLogger:
    """Log scalars (``train/``, ``eval/``, ``time/`` prefixes), images and tables of one job.

    Args:
        cfg: the job's resolved config (its ``logger`` node picks the backend).
        run_dir: the job's output directory.
        job_type: ``"train"`` or ``"eval"``.
        resume: append to an existing ``metrics.csv`` (resumed runs) instead of starting a new one.
    """

    def __init__(self, cfg: DictConfig, run_dir, job_type: str = "train", resume: bool = False):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        backend = option(cfg.logger.backend)
        self._csv = None
        if backend in ("csv", "wandb"):
            path = self.run_dir / ("metrics.csv" if job_type == "train" else f"{job_type}_metrics.csv")
            new = not (resume and path.exists())
            self._csv_file = open(path, "w" if new else "a", newline="")
            self._csv = csv.writer(self._csv_file)
            if new:
                self._csv.writerow(["step", "key", "value"])
        self._wandb = self._make_wandb(cfg, job_type) if backend == "wandb" else None

    def _make_wandb(self, cfg: DictConfig, job_type: str):
        from torchrl.record.loggers.wandb import WandbLogger

        c = cfg.logger
        name = f"{option(cfg.scenario.name)}-{option(cfg.algo.name)}-{cfg.ablation}-s{cfg.seed}"
        return WandbLogger(
            exp_name=name,
            save_dir=str(self.run_dir),
            project=c.project,
            log_env_packages=False,
            mode=c.mode,
            group=c.group,
            job_type=job_type,
            tags=list(c.tags),
            config=OmegaConf.to_container(cfg, resolve=True, enum_to_str=True),
            reinit="finish_previous",
        )

    @property
    def wandb_run(self):
        """The wandb run, or None without the wandb backend."""
        return None if self._wandb is None else self._wandb.experiment

    def log(self, metrics: dict[str, float], step: int) -> None:
        """Log scalar metrics at ``step`` (env frames for training)."""
        clean = {k: float(v) for k, v in metrics.items() if v is not None and not math.isnan(float(v))}
        if self._csv is not None:
            self._csv.writerows([step, k, v] for k, v in clean.items())
            self._csv_file.flush()
        if self._wandb is not None:
            self.wandb_run.log(clean, step=step)

    def log_image(self, key: str, path, step: int) -> None:
        """Log a PNG file (wandb only; the file itself stays in the run directory)."""
        if self._wandb is not None:
            import wandb

            self.wandb_run.log({key: wandb.Image(str(path))}, step=step)

    def log_table(self, key: str, columns: list[str], rows: list[list], step: int) -> None:
        """Log a table (wandb only; eval tables are also written as JSON by the caller)."""
        if self._wandb is not None:
            import wandb

            self.wandb_run.log({key: wandb.Table(columns=columns, data=rows)}, step=step)

    def finish(self) -> None:
        """Close the CSV file and finish the wandb run (idempotent)."""
        if self._csv is not None:
            self._csv_file.close()
            self._csv = None
        if self._wandb is not None:
            self.wandb_run.finish()
            self._wandb = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.finish()
        return False
