# @package _global_
# The baselines issue: one run per baseline and scenario at the main job's budget (15 iterations x 32 envs in the
# twin), each evaluated on the same 10 held-out PyBullet episodes per scenario (paired across methods). The
# planner rows train nothing and go straight to the evaluation.
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=qrl,htron_style
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=terp_style
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=ganav_style,random
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=pursuit algo.route=oracle,distance,none
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=ganav_style ablation=safe_margin
#   quasinav-train -m experiment=baselines hydra/launcher=local algo=pursuit algo.route=oracle,distance ablation=safe_margin
#   quasinav-aggregate --in outputs/sweeps/baselines --out results/baselines
experiment: baselines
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
  episodes: 10
  max_steps: 600
  workers: 1  # the local launcher already runs two jobs at once on two cores
hydra:
  sweeper:
    params:
      scenario: undulating,hill,directional
      algo: qrl,terp_style,htron_style
