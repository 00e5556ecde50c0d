"""``quasinav-eval``: evaluate a trained run's latest checkpoint on the held-out episodes.

It starts from the run's own settings (its ``config.yaml``, ``eval`` included), applies the ``eval.*``
overrides given, writes ``<run_dir>/eval/<time>/eval.json`` and prints the metrics and that path.

Example::

    quasinav-eval run_dir=outputs/runs/hill/quasinav-full/seed0/20261212-101500 eval.episodes=20
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from quasinav.config.compose import job_config
from quasinav.config.paths import config_dir
from quasinav.config.schema import option, register_configs
from quasinav.evaluation.records import dumps

log = logging.getLogger("quasinav")

register_configs()


def evaluate_run(run_dir, cfg: DictConfig, out_dir) -> dict:
    """Evaluate the run's latest checkpoint under ``cfg`` (the run's config); writes ``eval.json`` into ``out_dir``."""
    from quasinav.training.checkpoint import latest_checkpoint, load_checkpoint
    from quasinav.training.loop import build, evaluate_learner

    env, learner = build(cfg)
    env.close()
    state = load_checkpoint(latest_checkpoint(run_dir))
    learner.load_state_dict(state["learner"])
    return evaluate_learner(cfg, learner, out_dir, state["frames"])


@hydra.main(version_base="1.3", config_path=config_dir(), config_name="eval")
def main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    run_cfg = job_config(cfg, hydra_cfg.overrides.task)
    e = run_cfg.eval
    log.info("evaluating %s: %d episodes of at most %d steps in %s", cfg.run_dir, e.episodes, e.max_steps,
             option(e.backend))
    out_dir = Path(hydra_cfg.runtime.output_dir)
    record = evaluate_run(cfg.run_dir, run_cfg, out_dir)
    print(dumps(record["metrics"], indent=2))
    print(f"wrote {out_dir / 'eval.json'}")


if __name__ == "__main__":
    main()
