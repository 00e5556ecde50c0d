# @package _global_
# Paper Table I: methods x scenarios, 5 seeds. quasinav-train -m experiment=table1
experiment: table1
iterations: 200
hydra:
  sweeper:
    params:
      scenario: undulating,hill,directional
      algo: quasinav,cpo,ppo_lag,ppo
      seed: range(0,5)
