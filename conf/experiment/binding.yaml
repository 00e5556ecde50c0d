# @package _global_
# Issue "safety that binds": the tightening x seed grid on hill and directional at the main job's budget, under
# a constraint that can bind: a paper-level limit (2% of steps) and a route graph with only the hard limits (no
# hand-set margin), so the policy must learn its own margin from the cost signal.
#   quasinav-train -m experiment=binding hydra/launcher=local
#   python scripts/safety_binding.py --in outputs/sweeps/binding/<time> --out results/safety
experiment: binding
iterations: 15
checkpoint_every: 5
algo:
  target_kl: 0.05
  cost_limit: 0.02
  route_margin_deg: 0.0
env:
  backend: twin
  num_envs: 32
  max_steps: 600
eval:
  backend: pybullet
  episodes: 20
  max_steps: 600
hydra:
  sweeper:
    params:
      scenario: hill,directional
      tightening: none,fixed,ucb,integral,pi
      seed: range(0,5)
