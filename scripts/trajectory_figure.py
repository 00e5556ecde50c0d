"""The paper's Fig. 4: every method's trajectory on one held-out PyBullet episode, over the terrain, one panel per
scenario, with the grid-optimal route (the oracle's) dashed over them.

    python scripts/trajectory_figure.py --in outputs/sweeps/table1 --seed 0 --episode 0 \
        --out results/figures/fig4_trajectories.png

Methods are the variants of ``quasinav-aggregate`` (runs grouped by their differing settings) and each is drawn from
its run of ``--seed``; the trajectory is the one the evaluation recorded (``<run>/episodes/<k>.json``), so the runs'
evaluation folders must be at hand (archives keep no episodes: rerun the sweep, or point at its output folder).
Every method of a scenario is checked to have driven the same held-out map, start and goal. Last line:
``trajectory_figure_methods: <methods drawn>``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from quasinav.analysis.aggregate import load_runs, parse_selection, runs_of_seed
from quasinav.cli.arguments import add_run_inputs
from quasinav.config.compose import run_config
from quasinav.evaluation.figures import save_figure, trajectories_figure
from quasinav.evaluation.held_out import held_out_episodes
from quasinav.evaluation.records import read_json


def scenario_panel(runs: dict[str, dict], episode: int) -> tuple[object, dict, tuple]:
    """``(scenario, routes, reference)`` for one scenario's ``runs`` (method label -> run record): each method's
    recorded trajectory on held-out episode ``episode``, labelled with its energy, and the grid-optimal route."""
    routes, oracle, scenario = {}, None, None
    for label, run in runs.items():
        path = Path(run["run_dir"]) / "episodes" / f"{episode}.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found: the trajectory figure needs the runs' evaluation episodes")
        record = read_json(path)
        episodes = held_out_episodes(run_config(run["run_dir"]))
        if episode >= len(episodes):
            raise ValueError(f"--episode {episode}: {run['run_dir']} evaluated {len(episodes)} episodes")
        here = episodes[episode]
        if scenario is not None and (here.seed != scenario.seed or not np.allclose(here.start, scenario.start)
                                     or not np.allclose(here.goal, scenario.goal)):
            raise ValueError(f"{run['run_dir']} drove another episode {episode} (map seed {here.seed}) than the "
                             f"other methods (map seed {scenario.seed})")
        scenario = here
        row = record["row"]
        routes[f"{label}: {row['energy_J']:.0f} J{'' if row['success'] else ' (failed)'}"] = record["positions"]
        oracle = (f"grid-optimal: {row['oracle_energy_J']:.0f} J", record["oracle_waypoints"])
    return scenario, routes, oracle


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_inputs(parser)
    parser.add_argument("--seed", type=int, default=0, help="each method's run of this seed is drawn")
    parser.add_argument("--episode", type=int, default=0, help="the held-out episode drawn")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    args = parser.parse_args(argv)
    if args.episode < 0:
        parser.error(f"--episode {args.episode}: must be >= 0")
    try:
        by_scenario = runs_of_seed(load_runs(args.inputs, select=parse_selection(args.select)), args.seed)
        if not by_scenario:
            raise ValueError(f"no run of seed {args.seed} below {', '.join(map(str, args.inputs))}")
        panels = {f"{name}, held-out episode {args.episode} (seed-{args.seed} runs)": scenario_panel(runs, args.episode)
                  for name, runs in sorted(by_scenario.items())}
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"trajectory_figure: {err}") from err
    print(f"wrote {save_figure(trajectories_figure(panels), args.out)}")
    print(f"trajectory_figure_methods: {sum(len(r) for r in by_scenario.values())}")


if __name__ == "__main__":
    main()
