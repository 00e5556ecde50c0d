# @package _global_
# Issue "a terrain-aware quasimetric, proven where routing matters": QuasiNav's learned routes (its terrain-aware,
# local-frame quasimetric as edge costs) against the same agent routing by edge length (ablation=route_distance),
# on the scenarios where the route's cost model matters (directional, undulating), at the main job's budget.
# Both variants of a seed evaluate on the same 20 held-out PyBullet terrains and start/goal pairs.
#   quasinav-train -m experiment=quasimetric_routes hydra/launcher=local
#   quasinav-aggregate --in outputs/sweeps/quasimetric_routes --archive results/runs/quasimetric_routes --out results/quasimetric_routes/in_loop
#   python scripts/paired_comparison.py --in results/runs/quasimetric_routes --key ablation --a full --b route_distance \
#       --out results/quasimetric_routes/in_loop.md
experiment: quasimetric_routes
iterations: 15
checkpoint_every: 5
algo:
  target_kl: 0.05
env:
  backend: twin
  num_envs: 32
  max_steps: 600
eval:
  backend: pybullet
  episodes: 20
  max_steps: 600
  workers: 1  # the local launcher already runs two jobs at once on two cores
hydra:
  sweeper:
    params:
      scenario: directional,undulating
      ablation: full,route_distance
      seed: 0,1,2,3,4
