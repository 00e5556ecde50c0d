# @package _global_
# Paper Table II: QuasiNav's ablations (full, no_embedding, no_tightening) and the controls that make them
# interpretable: route_distance (the planner without a cost model), route_oracle (privileged true-energy routes),
# no_route (the embedding without the planner) and safe_margin (the hand-set 5 deg planner margin) x 3 scenarios
# x 5 seeds, at Table I's budget (15 iterations x 32 envs x <= 600 steps) under the defaults: no planner margin
# but in safe_margin, so the safety constraint can bind and the tightening ablation can show. Every run is
# evaluated on the same 20 held-out PyBullet episodes per scenario.
# Cells other sweeps already hold, with the same settings, are not rerun: `full` and `route_distance` on directional
# and undulating are results/runs/quasimetric_routes, and `safe_margin` on every scenario is Table I's QuasiNav run
# (results/runs/table1; the preset's name is no setting, so they are one variant). The chunks, then the tables:
#   quasinav-train -m experiment=table2 hydra/launcher=local scenario=hill \
#       ablation=full,no_embedding,no_tightening,route_distance,route_oracle,no_route hydra.sweep.dir=outputs/sweeps/table2/hill
#   quasinav-train -m experiment=table2 hydra/launcher=local scenario=directional \
#       ablation=no_embedding,no_tightening,route_oracle,no_route hydra.sweep.dir=outputs/sweeps/table2/directional
#   (the same for undulating). The chunks in results/runs/table2: <scenario>_012 (seed=0,1,2) and <scenario>_34
#   (seed=3,4) for all three scenarios: 5 seeds per cell.
#   quasinav-aggregate --in outputs/sweeps/table2 --archive results/runs/table2 --out results/tables/table2
#   quasinav-aggregate --in results/runs/table2 results/runs/quasimetric_routes results/runs/table1 \
#       --select algo.name=quasinav --out results/tables/table2
#   python scripts/paired_comparison.py --in results/runs/table2 results/runs/quasimetric_routes results/runs/table1 \
#       --select algo.name=quasinav --key ablation --a full \
#       --b no_embedding no_tightening route_distance route_oracle no_route safe_margin --out results/tables/table2_paired.md
experiment: table2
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
    params:  # seed slowest: a chunk cut short still has every configuration at its first seeds
      seed: 0,1,2,3,4
      scenario: undulating,hill,directional
      ablation: full,no_embedding,no_tightening,route_distance,route_oracle,no_route,safe_margin
