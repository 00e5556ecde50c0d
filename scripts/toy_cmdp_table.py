"""Toy-CMDP table: CPO with each tightening variant over several seeds.

Runs ``quasinav.validation.toy_cmdp.run_toy_cmdp`` for ``none, ucb, integral, pi, fixed`` (``fixed`` uses
the time- and seed-average of the ``pi`` margin, measured in this run) plus plain CPO with the
omnisafe/safepo dual sign (r negated) as a regression illustration. Prints a markdown table and
writes it to ``results/toy_cmdp.md`` with the command, machine and seeds.

    python scripts/toy_cmdp_table.py --seeds 0 1 2 3 4 --iterations 150
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import torch

import quasinav.safe.dual as dual
from quasinav.safe import make_tightener
from quasinav.validation.toy_cmdp import ToyRun, run_toy_cmdp
from quasinav.analysis.reports import script_command, write_report


def _mean_std(xs: list[float], fmt: str) -> str:
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return f"{format(statistics.mean(xs), fmt)} ± {format(sd, fmt)}"


def _row(name: str, runs: list[ToyRun], delta: float, late: int) -> str:
    freq = [r.violation_frequency(delta, late) for r in runs]
    excess = [statistics.mean(max(0.0, x - delta) for x in r.true_rate[late:]) for r in runs]
    final = [r.true_rate[-1] for r in runs]
    ret = [r.expected_return[-1] for r in runs]
    margin = [statistics.mean(r.margin) for r in runs]
    cells = [
        _mean_std(freq, ".3f"),
        _mean_std(excess, ".4f"),
        _mean_std(final, ".3f"),
        _mean_std(ret, ".3f"),
        f"{statistics.mean(margin):.4f}",
    ]
    return f"| {name} | " + " | ".join(cells) + " |"


def _machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    if Path("/proc/cpuinfo").exists():
        names = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    return f"{platform.node()}: {cpu}, {os.cpu_count()} logical CPUs, {platform.platform()}, torch {torch.__version__}, 1 torch thread"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--iterations", type=int, default=150)
    ap.add_argument("--n-samples", type=int, default=200, help="one-step episodes per iteration")
    ap.add_argument("--horizon", type=int, default=10, help="episode length of the multi-step table")
    ap.add_argument("--late", type=int, default=30, help="first iteration counted as 'late'")
    ap.add_argument("--delta-v", type=float, default=0.1)
    ap.add_argument("--out", type=Path, default=Path("results/toy_cmdp.md"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()

    def runs(kind: str, horizon: int = 1, **kw) -> list[ToyRun]:
        n = args.n_samples * (1 if horizon == 1 else 2)
        return [
            run_toy_cmdp(
                make_tightener(kind, args.delta_v, **kw),
                seed=s,
                iterations=args.iterations,
                n_samples=n,
                horizon=horizon,
            )
            for s in args.seeds
        ]

    results = {kind: runs(kind) for kind in ("none", "ucb", "integral", "pi")}
    pi_margin = statistics.mean(m for r in results["pi"] for m in r.margin)
    results["fixed"] = runs("fixed", margin=pi_margin)
    correct = dual.solve_cpo_dual
    dual.solve_cpo_dual = lambda q, r, s, c, kl: correct(q, -r, s, c, kl)
    try:
        flipped = runs("none")
    finally:
        dual.solve_cpo_dual = correct
    multi = {kind: runs(kind, horizon=args.horizon) for kind in ("none", "pi")}
    elapsed = time.perf_counter() - t0

    header = [
        "# Toy CMDP: CPO with adaptive constraint tightening",
        "",
        f"Command: `{script_command(__file__)}`",
        f"Machine: {_machine()}",
        f"Seeds: {args.seeds}; {args.iterations} iterations of {args.n_samples} one-step episodes; delta_v = {args.delta_v}; "
        f"late iterations = {args.late}..{args.iterations - 1}; wall time {elapsed:.0f} s.",
        "",
        "One-step Gaussian CMDP (quasinav/validation/toy_cmdp.py): true violation "
        "rate P(a0 > 1) and expected return are exact for the policy after each update. Cells are mean ± std "
        "over seeds. viol-freq: fraction of late iterations with true rate > delta_v; mean excess: mean of "
        "max(0, rate - delta_v) over late iterations; final: after the last update; margin: mean m_k. "
        f"`fixed` uses the mean pi margin of this run ({pi_margin:.4f}). `none, flipped sign` is plain CPO with the "
        "omnisafe/safepo dual (r negated), kept as a regression illustration.",
        "",
        "| variant | viol-freq | mean excess | final true rate | final return | mean margin |",
        "|---|---|---|---|---|---|",
    ]
    rows = [_row(kind, results[kind], args.delta_v, args.late) for kind in ("none", "ucb", "integral", "pi", "fixed")]
    rows.append(_row("none, flipped sign", flipped, args.delta_v, args.late))
    rows += [
        "",
        f"Multi-step episodes: {args.horizon} steps each, {2 * args.n_samples} steps per iteration, "
        "GAE advantages (reward 0.99/0.95, cost 1/1), same CPO settings; return is per step.",
        "",
        "| variant | viol-freq | mean excess | final true rate | final return | mean margin |",
        "|---|---|---|---|---|---|",
    ]
    rows += [_row(f"{kind}, horizon {args.horizon}", multi[kind], args.delta_v, args.late) for kind in ("none", "pi")]
    write_report(args.out, header + rows)


if __name__ == "__main__":
    main()
