"""Roll out a random policy in HuskyTerrainEnv and save the top-down trajectory PNG (and optionally a camera frame).

    python scripts/rollout_random.py --scenario hill --steps 300 --out results/random_hill.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from quasinav.costs import Failure
from quasinav.envs import HuskyTerrainEnv
from quasinav.evaluation.figures import save_scenario_figure
from quasinav.terrain import SCENARIO_NAMES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hill", choices=SCENARIO_NAMES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--out", type=Path, default=Path("results/random_rollout.png"))
    parser.add_argument("--camera", action="store_true", help="also save a PyBullet chase-camera frame")
    args = parser.parse_args()

    torch.manual_seed(args.seed)  # the random policy samples the action spec with torch's global generator
    env = HuskyTerrainEnv(args.scenario, seed=args.seed, max_steps=args.steps)
    td = env.rollout(args.steps)[0]  # stops at the first episode end
    nxt = td["next"]
    xy = np.concatenate([td["pose"][:1, :2].numpy(), nxt["pose"][:, :2].numpy()])
    reason = Failure(int(nxt["failure_reason"][-1])).name
    outcome = "success" if bool(nxt["success"][-1]) else ("time limit" if bool(nxt["truncated"][-1]) else reason)
    title = f"random policy, {args.scenario} seed {args.seed}: {len(td)} steps, {outcome}"
    path = save_scenario_figure(env.maps.scenarios[int(env.map_ids[0])], args.out, {"trajectory": xy}, title=title)
    print(f"steps: {len(td)}  outcome: {outcome}")
    print(f"return: {float(nxt['reward'].sum()):.2f}  cost: {float(nxt['cost'].sum()):.3f}  "
          f"energy: {float(nxt['energy'].sum()):.1f} J  wheel_energy: {float(nxt['wheel_energy'].sum()):.1f} J  "
          f"unsafe steps: {int(nxt['unsafe'].sum())}")
    print(f"saved: {path}")
    if args.camera:
        from PIL import Image

        frame = args.out.with_name(args.out.stem + "_camera.png")
        Image.fromarray(env.camera_image()).save(frame)
        print(f"saved: {frame}")
    env.close()


if __name__ == "__main__":
    main()
