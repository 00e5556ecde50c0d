"""Forward+backward time of every quasimetric head, as ratios to the d_H head, in one run.

Sizes default to ``conf/quasimetric/*.yaml`` (dim 64, 8 components, batch 256): paired
distances ``d(x_i, y_i)`` and the ``B x B`` table ``pairwise(x, y)``. ``asym_norm/broadcast``
is d_H's table through the generic broadcast path, to show what its exact ``cdist`` path saves.

    PYTHONPATH=. python scripts/bench_quasimetric.py
"""

from __future__ import annotations

import argparse
import functools
import platform

import torch
from torch.utils.benchmark import Timer

from quasinav.quasimetrics import AsymmetricNormHead, IQEHead, MRNHead, QuasimetricHead, SumHead


def heads(dim: int, components: int) -> dict[str, QuasimetricHead]:
    return {
        "asym_norm": AsymmetricNormHead(dim),
        "iqe": IQEHead(dim, components=components),
        "iqe_sum": IQEHead(dim, components=components, reduction="sum"),
        "mrn": MRNHead(dim),
        "asym_norm+iqe": SumHead(AsymmetricNormHead(dim), IQEHead(dim, components=components)),
    }


def time_fwd_bwd(fn, x, y, min_run_time: float) -> float:
    """Median seconds of ``fn(x, y).sum().backward()``."""

    def step():
        x.grad = y.grad = None
        fn(x, y).sum().backward()
        if x.is_cuda:
            torch.cuda.synchronize()

    step()  # warm-up
    return Timer("step()", globals={"step": step}).blocked_autorange(min_run_time=min_run_time).median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dim", type=int, default=64)
    parser.add_argument("--components", type=int, default=8)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--min-run-time", type=float, default=0.5)
    args = parser.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    x = torch.randn(args.batch, args.dim, device=device, requires_grad=True)
    y = torch.randn(args.batch, args.dim, device=device, requires_grad=True)
    print(
        f"# {platform.processor() or platform.machine()}, device {device}, {args.threads} threads, "
        f"torch {torch.__version__}; B={args.batch}, dim={args.dim}, components={args.components}"
    )
    times: dict[tuple[str, str], float] = {}
    for name, head in heads(args.dim, args.components).items():
        head = head.to(device)
        times[name, "paired"] = time_fwd_bwd(head, x, y, args.min_run_time)
        times[name, "pairwise"] = time_fwd_bwd(head.pairwise, x, y, args.min_run_time)
        if name == "asym_norm":
            broadcast = functools.partial(QuasimetricHead._pairwise, head)
            times["asym_norm/broadcast", "pairwise"] = time_fwd_bwd(broadcast, x, y, args.min_run_time)
    print(f"{'head':<22}{'mode':<10}{'ms':>10}{'x asym_norm':>14}")
    for (name, mode), t in times.items():
        print(f"{name:<22}{mode:<10}{1e3 * t:>10.3f}{t / times['asym_norm', mode]:>14.2f}")
    print(f"iqe_over_asym_norm_pairwise_ratio: {times['iqe', 'pairwise'] / times['asym_norm', 'pairwise']:.2f}")


if __name__ == "__main__":
    main()
