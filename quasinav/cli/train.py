"""``quasinav-train``: train one run (or a ``-m`` sweep) from ``conf/train.yaml``.

Examples::

    quasinav-train scenario=hill algo=quasinav iterations=50
    quasinav-train -m experiment=smoke tightening=none,ucb seed=0,1
    quasinav-train -m sweep=ablations hydra/launcher=local
    quasinav-train resume=outputs/runs/hill/quasinav-full/seed0/20261212-101500 iterations=100

Every job's config is checked before Hydra creates its directory (:mod:`quasinav.cli.preflight`);
``resume=<run>`` continues the run in its own directory from its own ``config.yaml``.
"""

from __future__ import annotations

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from quasinav.cli.preflight import require_launcher_plugin
from quasinav.config.compose import job_config
from quasinav.config.paths import config_dir
from quasinav.config.schema import register_configs

log = logging.getLogger("quasinav")

register_configs()


def _summary(record: dict) -> str:
    m = record["metrics"]
    per_m = m["energy_per_progress_m"]
    energy = "n/a (no progress)" if per_m != per_m else f"{per_m:.1f}"
    return (f"eval ({record['backend']}, {record['episodes']} episodes): success {100 * m['success_rate']:.1f}%, "
            f"{energy} J per m of progress to the goal, violations {100 * m['violation_rate']:.2f}% of steps")


@hydra.main(version_base="1.3", config_path=config_dir(), config_name="train")
def _train(cfg: DictConfig) -> None:
    from quasinav.training.loop import run  # heavy imports after Hydra has parsed the command line

    hydra_cfg = HydraConfig.get()
    cfg = job_config(cfg, hydra_cfg.overrides.task)
    out_dir = cfg.resume or hydra_cfg.runtime.output_dir
    result = run(cfg, out_dir)
    log.info("%s: %d iterations, %d frames, run dir %s", result["status"], result["iterations"], result["frames"],
             out_dir)
    if result["eval"]:
        log.info(_summary(result["eval"]))


def main() -> None:
    """The ``quasinav-train`` entry point."""
    require_launcher_plugin("quasinav-train", sys.argv[1:])
    _train()


if __name__ == "__main__":
    main()
