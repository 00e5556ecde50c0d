# @package _global_
# Tightening variants x 5 seeds. quasinav-train -m sweep=tightening
hydra:
  sweeper:
    params:
      tightening: none,ucb,integral,pi,fixed
      seed: range(0,5)
