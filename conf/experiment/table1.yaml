# @package _global_
# Paper Table I: every method x scenario x 5 seeds at one budget (the main job's: 15 iterations x 32 envs x <= 600
# steps, about 170-210k twin frames per run, a fifth of the paper's 1M steps), each run evaluated in PyBullet on
# the same 20 held-out terrains and start/goal pairs per scenario. Every method runs with the main job's 5 deg
# planner margin (ablation=safe_margin; it changes only the methods that plan a route). Runs accumulate across
# sessions in results/runs/table1 (quasinav-aggregate --archive); the tables regenerate from there.
#   quasinav-train -m experiment=table1 hydra/launcher=local scenario=directional      # one scenario per chunk
#   quasinav-train -m experiment=table1 hydra/launcher=local algo=pursuit algo.route=oracle,distance,none seed=0
#   quasinav-train -m experiment=table1 hydra/launcher=local algo=random seed=0
#   quasinav-aggregate --in outputs/sweeps/table1 --archive results/runs/table1 --out results/tables/table1
#   python scripts/paired_comparison.py --in results/runs/table1 --key algo.name --a quasinav \
#       --b qrl terp_style htron_style ganav_style cpo ppo_lag ppo --out results/tables/table1_paired.md
defaults:
  - override /ablation: safe_margin
experiment: table1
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
    params:  # seed slowest: a chunk cut short still has every method at its first seeds
      seed: 0,1,2,3,4
      scenario: undulating,hill,directional
      algo: quasinav,qrl,terp_style,htron_style,ganav_style,cpo,ppo_lag,ppo
