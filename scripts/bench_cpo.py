"""Benchmark: one CPO update vs one PPO(-Lagrangian) update on the same batch and networks.

CPO update = both GAEs + ``CPOStep`` (CG, dual, line search) on the full batch + critic epochs.
PPO update = both GAEs + the same number of epochs/minibatches of ``PPOLagrangianLoss`` (actor and
both critics). Each update starts from the same initial networks; the median of ``--repeats``
timings is reported, measured in this run, with the realised KL and CG residual of the CPO step.

    python scripts/bench_cpo.py --repeats 5
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import torch

from quasinav.objectives import CPOLoss, PPOLagrangianLoss
from quasinav.safe import CPOStep, LagrangeMultiplier, episode_violation_stats
from quasinav.validation.toy_cmdp import make_actor, make_critic, synthetic_batch


def _minibatches(batch, size: int, gen: torch.Generator):
    flat = batch.reshape(-1)
    perm = torch.randperm(flat.shape[0], generator=gen)
    for i in range(0, flat.shape[0], size):
        yield flat[perm[i : i + size]]


def cpo_update(nets, batch, args) -> dict:
    actor, critic, cost_critic = copy.deepcopy(nets)
    loss = CPOLoss(actor, critic, cost_critic)
    loss.set_keys(cost="unsafe")
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam([*critic.parameters(), *cost_critic.parameters()], lr=1e-3)
    gen = torch.Generator().manual_seed(0)
    t0 = time.perf_counter()
    td = loss.estimate_advantages(batch.copy())
    stats = episode_violation_stats(td)
    step = CPOStep(actor.parameters(), target_kl=0.01, cg_iters=args.cg_iters)
    t_step = time.perf_counter()
    info = step(loss, td, c=stats.rate_mean - args.limit)
    t_step = time.perf_counter() - t_step
    for _ in range(args.epochs):
        for mb in _minibatches(td, args.minibatch, gen):
            out = loss(mb)
            optim.zero_grad()
            (out["loss_critic"] + out["loss_cost_critic"]).backward()
            optim.step()
    return {"time": time.perf_counter() - t0, "step_time": t_step, "info": info}


def ppo_update(nets, batch, args) -> dict:
    actor, critic, cost_critic = copy.deepcopy(nets)
    loss = PPOLagrangianLoss(actor, critic, cost_critic, multiplier=LagrangeMultiplier(init=0.5))
    loss.set_keys(cost="unsafe")
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    gen = torch.Generator().manual_seed(0)
    t0 = time.perf_counter()
    td = loss.estimate_advantages(batch.copy())
    for _ in range(args.epochs):
        for mb in _minibatches(td, args.minibatch, gen):
            out = loss(mb)
            optim.zero_grad()
            sum(v for k, v in out.items() if k.startswith("loss_")).backward()
            optim.step()
    return {"time": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--obs-dim", type=int, default=32)
    ap.add_argument("--act-dim", type=int, default=2)
    ap.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=256, help="time steps per env in the batch")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--minibatch", type=int, default=128)
    ap.add_argument("--cg-iters", type=int, default=10)
    ap.add_argument("--limit", type=float, default=0.25, help="violation-rate limit d (batch rate is ~0.2)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    actor = make_actor(args.obs_dim, args.act_dim, hidden=args.hidden, distribution="tanh_normal")
    nets = (actor, make_critic(args.obs_dim, hidden=args.hidden), make_critic(args.obs_dim, "cost_value", hidden=args.hidden))
    batch = synthetic_batch(actor, args.obs_dim, [args.envs, args.steps])
    print(f"batch {args.envs}x{args.steps}, obs {args.obs_dim}, act {args.act_dim}, hidden {args.hidden}, "
          f"{args.epochs} critic/PPO epochs of minibatch {args.minibatch}, {args.threads} thread(s), "
          f"torch {torch.__version__}")
    cpo, ppo = [], []
    for _ in range(args.repeats):  # interleaved, so background load hits both alike
        cpo.append(cpo_update(nets, batch, args))
        ppo.append(ppo_update(nets, batch, args))
    t_cpo = statistics.median(r["time"] for r in cpo)
    t_ppo = statistics.median(r["time"] for r in ppo)
    info = cpo[0]["info"]
    print(f"cpo_update_s (median of {args.repeats}): {t_cpo:.4f}")
    print(f"  of which CPOStep (CG + dual + line search): {statistics.median(r['step_time'] for r in cpo):.4f}")
    print(f"ppo_update_s (median of {args.repeats}): {t_ppo:.4f}")
    print(f"cpo_gap_c: {info.c:.4f}  cpo_case: {info.case}  accepted: {info.accepted}  backtracks: {info.backtracks}")
    print(f"cpo_realised_kl: {info.kl:.3e}  (target 1e-2)")
    print(f"cpo_cg_relative_residual: {info.cg_residual:.3e}  ({info.cg_iterations} iterations)")
    print(f"cpo_over_ppo_update_ratio: {t_cpo / t_ppo:.3f}")


if __name__ == "__main__":
    main()
