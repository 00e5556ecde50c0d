"""Sanity anchor on Safety-Gymnasium: our CPO next to our PPO-Lagrangian at a reduced budget.

SafetyPointGoal1-v0 through torchrl's ``SafetyGymnasiumEnv`` (cost at ``("next", "cost")``),
1000-step episodes, cost limit 25 per episode = per-step rate 0.025 (the constraint unit of
QuasiNav). Each iteration collects ``--steps`` steps (whole episodes), then CPO does one
``CPOStep`` + critic epochs and PPO-Lagrangian (PID multiplier) does PPO epochs. Writes the
per-iteration episodic return/cost curves to ``--out``.

safety-gymnasium 1.0.0 needs Python <= 3.10 (its dataclasses use ndarray defaults, which 3.11
rejects) and gymnasium 0.28.1; it is NOT a project dependency. Run it from a separate venv:

    python scripts/safety_gym_anchor.py --iterations 10 --steps 4000 --seed 0
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch
from torchrl.envs import DoubleToFloat, TransformedEnv
from torchrl.envs.libs.safety_gymnasium import SafetyGymnasiumEnv

from quasinav.objectives import CPOLoss, PPOLagrangianLoss
from quasinav.safe import CPOStep, PIDLagrangeMultiplier, episode_violation_stats
from quasinav.validation.toy_cmdp import make_actor, make_critic
from quasinav.analysis.reports import script_command, write_report

TASK, EP_LEN, COST_LIMIT = "SafetyPointGoal1-v0", 1000, 25.0


def _collect(env, actor, steps: int):
    with torch.no_grad():
        td = env.rollout(steps, actor, break_when_any_done=False)
    td["next", "cost"] = td["next", "cost"].reshape(*td.batch_size, 1).float()
    return td


def _episode_metrics(td) -> tuple[float, float]:
    n_ep = max(int(td["next", "done"].sum()), 1)
    return float(td["next", "reward"].sum()) / n_ep, float(td["next", "cost"].sum()) / n_ep


def _minibatches(td, size: int):
    perm = torch.randperm(td.shape[0])
    for i in range(0, td.shape[0], size):
        yield td[perm[i : i + size]]


def train(algo: str, args) -> list[tuple[float, float, str]]:
    torch.manual_seed(args.seed)
    env = TransformedEnv(SafetyGymnasiumEnv(TASK), DoubleToFloat())
    env.set_seed(args.seed)
    obs_dim = env.observation_spec["observation"].shape[-1]
    actor = make_actor(obs_dim, 2, hidden=(64, 64), distribution="tanh_normal", init_scale=0.6)
    critic, cost_critic = make_critic(obs_dim, hidden=(64, 64)), make_critic(obs_dim, "cost_value", hidden=(64, 64))
    rate_limit = COST_LIMIT / EP_LEN
    if algo == "cpo":
        loss = CPOLoss(actor, critic, cost_critic, critic_l2=1e-3)
        step = CPOStep(actor.parameters(), target_kl=0.01, cg_iters=15)
        optim = torch.optim.Adam([*critic.parameters(), *cost_critic.parameters()], lr=1e-3)
    else:
        loss = PPOLagrangianLoss(actor, critic, cost_critic, multiplier=PIDLagrangeMultiplier(kp=1.0, ki=5.0, kd=1.0))
        optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    loss.set_keys(cost="cost")
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    curve = []
    for it in range(args.iterations):
        t0 = time.perf_counter()
        td = loss.estimate_advantages(_collect(env, actor, args.steps))
        ret, cost = _episode_metrics(td)
        gap = episode_violation_stats(td, key=("next", "cost")).rate_mean - rate_limit
        if algo == "cpo":
            info = step(loss, td, c=gap)
            note = f"case {info.case}, {'accepted' if info.accepted else 'rejected'}, KL {info.kl:.1e}"
            keep = lambda out: out["loss_critic"] + out["loss_cost_critic"]  # noqa: E731
        else:
            note = f"lambda {loss.multiplier.update(gap):.2f}"
            keep = lambda out: sum(v for k, v in out.items() if k.startswith("loss_"))  # noqa: E731
        flat = td.reshape(-1)
        for _ in range(10):
            for mb in _minibatches(flat, 128):
                optim.zero_grad()
                keep(loss(mb)).backward()
                optim.step()
        curve.append((ret, cost, note))
        print(f"{algo} it {it}: return {ret:.2f} cost {cost:.1f} {note} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return curve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/safety_gym_anchor.md"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    curves = {algo: train(algo, args) for algo in ("cpo", "ppo_lagrangian")}
    lines = [
        f"# Safety-Gymnasium anchor: {TASK}, cost limit {COST_LIMIT:g}",
        "",
        f"Command: `{script_command(__file__)}` "
        f"(Python {sys.version.split()[0]}, torch {torch.__version__}); seed {args.seed}; "
        f"{args.iterations} iterations x {args.steps} steps = {args.iterations * args.steps} steps per algorithm "
        "(omnisafe's table uses 1e7).",
        "",
        "Return and cost are per episode, measured on the batch collected before each update "
        "(gap c = batch rate - 0.025).",
        "",
        "| iteration | CPO return | CPO cost | CPO step | PPO-Lag return | PPO-Lag cost | PPO-Lag multiplier |",
        "|---|---|---|---|---|---|---|",
    ]
    for it, (c, p) in enumerate(zip(curves["cpo"], curves["ppo_lagrangian"])):
        lines.append(f"| {it} | {c[0]:.2f} | {c[1]:.1f} | {c[2]} | {p[0]:.2f} | {p[1]:.1f} | {p[2]} |")
    last = max(1, args.iterations // 3)
    for algo, curve in curves.items():
        lines.append("")
        lines.append(
            f"{algo}: mean of the last {last} iterations: return {statistics.mean(r for r, _, _ in curve[-last:]):.2f}, "
            f"cost {statistics.mean(c for _, c, _ in curve[-last:]):.1f}"
        )
    write_report(args.out, lines)


if __name__ == "__main__":
    main()
