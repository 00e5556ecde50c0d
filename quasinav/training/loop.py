"""The training loop: ``run(cfg, out_dir)`` (no Hydra inside; ``quasinav-train`` is a thin wrapper).

Each iteration: reseed (torch and the env's episode draws) from (seed, iteration), collect one whole
episode per env, update the learner, log, and checkpoint every ``checkpoint_every`` iterations and at the
end. Because nothing but the learner's state carries over between iterations, ``resume=<run dir>``
continues a run bit for bit. SIGTERM/SIGINT (cluster preemption, Ctrl-C) finish the current iteration,
write a checkpoint and return cleanly.
"""

from __future__ import annotations

import logging
import signal
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf
from tqdm import tqdm

from quasinav.agent import Learner, make_env
from quasinav.agent.collect import derived_seed
from quasinav.agent.env_factory import env_settings
from quasinav.config.compose import RESUME_INSENSITIVE
from quasinav.config.schema import option
from quasinav.evaluation.held_out import evaluate_policy
from quasinav.terrain import make_scenario
from quasinav.training.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from quasinav.training.provenance import run_provenance
from quasinav.training.run_logger import RunLogger

__all__ = ["run", "build", "evaluate_learner", "RESUME_INSENSITIVE"]

log = logging.getLogger(__name__)

def build(cfg):
    """The training env (over the training maps) and the learner."""
    scenarios = [make_scenario(option(cfg.scenario.name), k, **dict(cfg.scenario.params))
                 for k in range(cfg.scenario.train_maps)]
    backend = option(cfg.env.backend)
    env = make_env(backend, scenarios, cfg.env.num_envs, cfg.seed, max_steps=cfg.env.max_steps,
                   device=cfg.env.device, qm_inputs=option(cfg.quasimetric.inputs), random_start_goal=True,
                   **env_settings(cfg.env, backend))
    space = env.action_spec.space
    obs_dim = env.observation_spec["observation"].shape[-1]
    learner = Learner(cfg.algo, cfg.tightening, cfg.quasimetric, obs_dim, space.low[0].cpu(), space.high[0].cpu(),
                      scenarios)
    return env, learner


def evaluate_learner(cfg, learner, out_dir, frames: int) -> dict:
    """Held-out evaluation of the learner's policy (and its quasimetric, if any); a rerun into the same
    ``out_dir`` reuses the episodes this very policy already finished there."""
    return evaluate_policy(cfg, learner.policy_for, out_dir, frames=frames, quasimetric=learner.quasimetric,
                           guidance_for=learner.guidance_for if learner.guidance is not None else None,
                           policy_id=f"frames{frames}-{learner.policy_fingerprint()}")


def _episode_metrics(batch, mask) -> dict[str, float]:
    last = mask.sum(1) - 1
    rows = torch.arange(mask.shape[0])
    nxt = batch["next"]
    m = mask.float()
    per_env = lambda key: (nxt[key].squeeze(-1) * m).sum(1)  # noqa: E731
    return {
        "train/episode_return": float(per_env("reward").mean()),
        "train/success_rate": float(nxt["success"].squeeze(-1)[rows, last].float().mean()),
        "train/violation_rate": float(per_env("unsafe").sum() / m.sum()),
        "train/episode_energy_J": float(per_env("energy").mean()),
        "train/episode_cost": float(per_env("cost").mean()),
        "train/episode_length": float(m.sum(1).mean()),
    }


def _resume_settings(cfg) -> dict:
    """The settings a resumption must match: all but :data:`RESUME_INSENSITIVE`."""
    plain = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    return {k: v for k, v in plain.items() if k not in RESUME_INSENSITIVE}


class _StopFlag:
    """Turns SIGTERM/SIGINT into a flag checked between iterations."""

    def __init__(self):
        self.signal = None
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGTERM, signal.SIGINT):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False


def run(cfg, out_dir) -> dict:
    """Train (or resume) one run in ``out_dir``; returns ``{"status", "iterations", "frames", "eval"}``."""
    out_dir = Path(out_dir)
    settings = _resume_settings(cfg)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)  # network initialisation
    env, learner = build(cfg)
    start, frames = 0, 0
    if cfg.resume:
        state = load_checkpoint(latest_checkpoint(cfg.resume), config=settings)
        learner.load_state_dict(state["learner"])
        start, frames = state["meta"]["iteration"], state["frames"]
        log.info("resumed %s at iteration %d (%d frames)", cfg.resume, start, frames)
    out_dir.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), out_dir / "config.yaml")

    def checkpoint(iteration: int) -> None:
        state = dict(learner=learner.state_dict(), frames=frames, torch_rng=torch.get_rng_state())
        path = save_checkpoint(latest_checkpoint(out_dir), state, config=settings, iteration=iteration)
        log.info("checkpoint %s (iteration %d)", path, iteration)

    status, result = "completed", {}
    if not learner.learns:
        log.info("algo.name=%s does not learn: no training iterations, straight to evaluation", option(cfg.algo.name))
    iterations = cfg.iterations if learner.learns else start
    with run_provenance(out_dir), RunLogger(cfg, out_dir, resume=bool(cfg.resume)) as logger, _StopFlag() as stop:
        bar = tqdm(total=iterations, initial=start, desc="train", unit="it", disable=None)
        iteration = start
        if not learner.learns:
            checkpoint(iteration)
        for iteration in range(start + 1, iterations + 1):
            seed = derived_seed(cfg.seed, iteration)
            torch.manual_seed(seed)
            env.set_seed(seed)
            t0 = time.perf_counter()
            batch, mask = learner.collect(env, cfg.env.max_steps)
            t1 = time.perf_counter()
            metrics = learner.update(batch, mask)
            t2 = time.perf_counter()
            n = int(mask.sum())
            frames += n
            metrics.update(_episode_metrics(batch, mask))
            metrics.update({"time/collect_s": t1 - t0, "time/update_s": t2 - t1, "time/frames_per_s": n / (t2 - t0),
                            "train/iteration": iteration})
            logger.log(metrics, step=frames)
            bar.update(1)
            bar.set_postfix(success=f"{metrics['train/success_rate']:.2f}",
                            viol=f"{metrics['train/violation_rate']:.3f}", fps=f"{n / (t2 - t0):.0f}")
            if cfg.eval.every and iteration % cfg.eval.every == 0 and iteration < iterations:
                record = evaluate_learner(cfg, learner, out_dir / f"eval_it{iteration}", frames)
                logger.log({f"eval/{k}": v for k, v in record["metrics"].items()}, step=frames)
            if iteration % cfg.checkpoint_every == 0 or iteration == iterations:
                checkpoint(iteration)
            if stop.signal:
                if iteration % cfg.checkpoint_every:
                    checkpoint(iteration)
                status = f"stopped by {stop.signal}"
                log.warning("%s after iteration %d: checkpoint written, exiting", stop.signal, iteration)
                break
        bar.close()
        env.close()
        if status == "completed":
            record = evaluate_learner(cfg, learner, out_dir, frames)
            logger.log({f"eval/{k}": v for k, v in record["metrics"].items()}, step=frames)
            logger.log_image("eval/trajectory", record["figure"], step=frames)
            rows = [[k, v] for k, v in record["metrics"].items()]
            logger.log_table("eval/summary", ["metric", "value"], rows, step=frames)
            result = record
    return dict(status=status, iterations=iteration, frames=frames, eval=result)
