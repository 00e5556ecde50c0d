# @package _global_
# Paper Table II: ablations on the hill scenario, 5 seeds. quasinav-train -m experiment=table2
experiment: table2
iterations: 200
hydra:
  sweeper:
    params:
      ablation: full,no_embedding,no_tightening
      seed: range(0,5)
