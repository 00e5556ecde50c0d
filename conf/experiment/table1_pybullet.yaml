# @package _global_
# The subset of Table I also trained in PyBullet (issue 17): QuasiNav and CPO on the hill, 3 seeds, at Table I's
# budget and settings, only the training backend differs. Paired with Table I's twin-trained runs on the same 20
# held-out PyBullet episodes, it measures what training in the twin changes.
#   quasinav-train -m experiment=table1_pybullet hydra/launcher=local
#   python scripts/paired_comparison.py --in results/runs/table1 results/runs/table1_pybullet --select scenario=hill \
#       --key env.backend --a twin --b pybullet --out results/tables/twin_vs_pybullet.md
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
