"""``quasinav-eval``: evaluate a trained run directory on the held-out episodes (PyBullet by default).

Example::

    quasinav-eval run_dir=outputs/runs/hill/quasinav-full/seed0/20261212-101500 eval.episodes=20
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from quasinav.config.paths import config_dir
from quasinav.config.compose import resolve_job_config
from quasinav.config.schema import TrainConfig, register_configs, validate

log = logging.getLogger("quasinav")

register_configs()


def load_run_config(run_dir: Path, eval_overrides) -> DictConfig:
    """The run's own config (``config.yaml``) with the evaluation settings replaced."""
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a quasinav-train run directory?")
    cfg = OmegaConf.merge(OmegaConf.structured(TrainConfig), OmegaConf.load(path), {"eval": eval_overrides})
    validate(cfg)
    return cfg


def evaluate_run(run_dir, eval_overrides, out_dir) -> dict:
    """Load the run's latest checkpoint and evaluate it; writes ``eval.json`` into ``out_dir``."""
    from quasinav.training.checkpoint import load_checkpoint
    from quasinav.training.loop import build, evaluate_learner

    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir, eval_overrides)
    env, learner = build(cfg)
    env.close()
    state = load_checkpoint(run_dir / "checkpoints" / "latest.pt")
    learner.load_state_dict(state["learner"])
    return evaluate_learner(cfg, learner, out_dir, state["frames"])


@hydra.main(version_base="1.3", config_path=config_dir(), config_name="eval")
def main(cfg: DictConfig) -> None:
    cfg = resolve_job_config(cfg)
    record = evaluate_run(cfg.run_dir, OmegaConf.to_container(cfg.eval), HydraConfig.get().runtime.output_dir)
    print(json.dumps(record["metrics"], indent=2))


if __name__ == "__main__":
    main()
