"""``quasinav-train``: train one run (or a ``-m`` sweep) from ``conf/train.yaml``.

Examples::

    quasinav-train scenario=hill algo=quasinav iterations=50
    quasinav-train -m ablation=full,no_embedding,no_tightening seed=0,1,2
    quasinav-train -m experiment=table2 hydra/launcher=local
    quasinav-train resume=outputs/runs/hill/quasinav-full/seed0/20261212-101500
"""

from __future__ import annotations

import logging

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from quasinav.config.paths import config_dir
from quasinav.config.compose import resolve_job_config
from quasinav.config.schema import register_configs

log = logging.getLogger("quasinav")

register_configs()


@hydra.main(version_base="1.3", config_path=config_dir(), config_name="train")
def main(cfg: DictConfig) -> None:
    from quasinav.training.loop import run  # heavy imports after Hydra has parsed the command line

    cfg = resolve_job_config(cfg)
    out_dir = cfg.resume or HydraConfig.get().runtime.output_dir
    result = run(cfg, out_dir)
    log.info("%s: %d iterations, %d frames, run dir %s", result["status"], result["iterations"], result["frames"],
             out_dir)
    if result["eval"]:
        m = result["eval"]["metrics"]
        log.info("eval (%s, %d episodes): success %.1f%%, %.1f J per straight m, violations %.2f%% of steps",
                 result["eval"]["backend"], result["eval"]["episodes"], 100 * m["success_rate"],
                 m["energy_per_straight_m"], 100 * m["violation_rate"])


if __name__ == "__main__":
    main()
