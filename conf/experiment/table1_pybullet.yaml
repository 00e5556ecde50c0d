# @package _global_
# The subset of Table I also trained in PyBullet (issue 17): QuasiNav and CPO on the hill, 3 seeds, at Table I's
# budget and settings, only the training backend differs. Paired with Table I's twin-trained runs on the same 20
# held-out PyBullet episodes, it measures what training in the twin changes.
# A PyBullet run costs 42-57 min on one core of a 2-core VM (about 9x a twin run), so it ran in two chunks
# (archived in results/runs/table1_pybullet/seed0 and .../seed12):
#   quasinav-train -m experiment=table1_pybullet hydra/launcher=local seed=0 hydra.sweep.dir=outputs/sweeps/table1_pybullet/seed0
#   quasinav-train -m experiment=table1_pybullet hydra/launcher=local seed=1,2 hydra.sweep.dir=outputs/sweeps/table1_pybullet/seed12
#   quasinav-aggregate --in outputs/sweeps/table1_pybullet/<chunk> --archive results/runs/table1_pybullet/<chunk> --out /tmp/x
#   python scripts/paired_comparison.py --in results/runs/table1/hill results/runs/table1/hill_4 \
#       results/runs/table1_pybullet --select algo.name=quasinav --key env.backend --a pybullet --b twin \
#       --out results/tables/twin_vs_pybullet_quasinav.md            (and algo.name=cpo into ..._cpo.md)
#   quasinav-aggregate --in results/runs/table1/hill/*_algo-{quasinav,cpo}+experiment-table1_seed[012] \
#       results/runs/table1_pybullet --out results/tables/twin_vs_pybullet     (tables and learning curves)
defaults:
  - table1
  - _self_
experiment: table1_pybullet
env:
  backend: pybullet
hydra:
  sweep:
    dir: outputs/sweeps/table1_pybullet
  sweeper:
    params:
      seed: 0,1,2
      scenario: hill
      algo: quasinav,cpo
