# @package _global_
# Issue "safety that binds": the tightening x seed grid on hill and directional at the main job's budget, under
# the defaults, where the constraint can bind: a paper-level limit (algo.cost_limit=0.02 of steps) and a route
# graph with only the hard limits (algo.route_margin_deg=0), so the policy must learn its own margin from the
# cost signal. The hand-set planner margin is the control (ablation=safe_margin), run as below.
#   quasinav-train -m experiment=binding hydra/launcher=local
#   quasinav-train -m experiment=binding hydra/launcher=local ablation=safe_margin tightening=none
#   quasinav-train -m experiment=binding hydra/launcher=local ablation=safe_margin tightening=pi scenario=hill
#   quasinav-train -m experiment=binding hydra/launcher=local scenario=hill tightening=none,pi algo.route_margin_deg=2.5
#   quasinav-aggregate --in outputs/sweeps/binding --archive results/runs/binding --out /tmp/binding
#   python scripts/safety_binding.py --in results/runs/binding --out results/safety
experiment: binding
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
    params:
      scenario: hill,directional
      tightening: none,fixed,ucb,integral,pi
      seed: range(0,5)
