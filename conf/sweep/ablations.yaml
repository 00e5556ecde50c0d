# @package _global_
# Committed grid: 3 ablations x 3 seeds. quasinav-train -m sweep=ablations
hydra:
  sweeper:
    params:
      ablation: full,no_embedding,no_tightening
      seed: range(0,3)
