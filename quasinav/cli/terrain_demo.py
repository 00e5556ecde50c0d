"""quasinav-terrain-demo: plan the grid-optimal route on each scenario, compare its energy with the straight
route's, print both and save one PNG per scenario (no learning).

    quasinav-terrain-demo --out results/terrain
    quasinav-terrain-demo --scenario hill --seed 3
"""

from __future__ import annotations

from pathlib import Path

from quasinav.cli.arguments import parser_for
from quasinav.planning import oracle_plan, straight_line_cost
from quasinav.evaluation.figures import save_scenario_figure
from quasinav.terrain import SCENARIO_NAMES, make_scenario


def run_demo(scenarios, seed: int, out: Path) -> list[dict]:
    """Plan each scenario, save its figure, return one result row per scenario."""
    rows = []
    for name in scenarios:
        sc = make_scenario(name, seed)
        plan = oracle_plan(sc.terrain, sc.start, sc.goal, sc)
        straight = straight_line_cost(sc.terrain, sc.start, sc.goal, sc)
        routes = {
            f"grid-optimal {plan.energy:.0f} J": plan.waypoints,
            f"straight {straight:.0f} J": [sc.start, sc.goal],
        }
        png = save_scenario_figure(sc, out / f"{name}_seed{seed}.png", routes)
        rows.append(dict(scenario=name, oracle_J=plan.energy, straight_J=straight, ratio=straight / plan.energy,
                         oracle_m=plan.length, png=str(png)))
    return rows


def main(argv=None) -> None:
    parser = parser_for("quasinav-terrain-demo", __doc__)
    parser.add_argument("--scenario", choices=SCENARIO_NAMES, nargs="*", default=list(SCENARIO_NAMES),
                        help="the scenarios to plan")
    parser.add_argument("--seed", type=int, default=0, help="the map seed of every scenario")
    parser.add_argument("--out", type=Path, default=Path("results/terrain"), help="folder for the PNGs")
    args = parser.parse_args(argv)
    rows = run_demo(args.scenario, args.seed, args.out)
    print(f"{'scenario':<12} {'oracle J':>9} {'straight J':>11} {'ratio':>6} {'oracle m':>9}  figure")
    for r in rows:
        print(f"{r['scenario']:<12} {r['oracle_J']:>9.0f} {r['straight_J']:>11.0f} {r['ratio']:>6.3f}"
              f" {r['oracle_m']:>9.1f}  {r['png']}")


if __name__ == "__main__":
    main()
