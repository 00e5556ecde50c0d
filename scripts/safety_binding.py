"""Record whether the safety constraint binds: ``binding.csv`` (one row per run and iteration), the violation
figure per tightener, and the held-out table (violations, episodes with a violation, success, energy; 95% CIs).

    quasinav-train -m experiment=binding hydra/launcher=local      # the tightening x seed x scenario grid
    quasinav-train -m experiment=binding hydra/launcher=local ablation=safe_margin tightening=none
    quasinav-train -m experiment=binding hydra/launcher=local ablation=safe_margin tightening=pi scenario=hill
    quasinav-train -m experiment=binding hydra/launcher=local scenario=hill tightening=none,pi algo.route_margin_deg=2.5
    quasinav-aggregate --in outputs/sweeps/binding --archive results/runs/binding --out /tmp/binding
    python scripts/safety_binding.py --in results/runs/binding --out results/safety

Last line: ``constraint_active_share_pi_after_5: <share of pi iterations > 5 with the constraint active>``
(the defaults' runs: the planner keeps no margin).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from quasinav.analysis.aggregate import find_runs, load_runs, write_tables
from quasinav.analysis.reports import machine_description, script_command
from quasinav.analysis.safety_binding import binding_rows, plot_binding, write_binding, write_safety_report


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--in", dest="inputs", type=Path, required=True, help="sweep (or runs) directory")
    parser.add_argument("--out", type=Path, default=Path("results/safety"))
    args = parser.parse_args(argv)
    rows = binding_rows(find_runs(args.inputs))
    if not rows:
        raise SystemExit(f"no CPO-family run (metrics.csv with cpo/case) below {args.inputs}")
    print(f"wrote {write_binding(rows, args.out / 'binding.csv')} ({len(rows)} rows)")
    print(f"wrote {plot_binding(rows, args.out / 'violation_vs_iteration.png')}")
    command = script_command(__file__, argv)
    runs = load_runs(args.inputs)
    for path in write_tables(runs, args.out, command):
        print(f"wrote {path}")
    print(f"wrote {write_safety_report(rows, runs, args.out / 'binding.md', command, machine_description())}")
    late = [r["constraint_active"] for r in rows
            if r["tightening"] == "pi" and r["variant"] == "full" and r["iteration"] > 5]
    print(f"constraint_active_share_pi_after_5: {np.mean(late) if late else float('nan'):.3f}")


if __name__ == "__main__":
    main()
