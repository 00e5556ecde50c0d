# QRL (Wang et al., 2023), re-implemented (quasinav.agent.algorithms.qrl): the quasimetric value d(s, g) learned
# with QRL's objective on the step energy (quasimetric.loss=cost, target=energy: QRL's -1 per step replaced by
# energy), and an on-policy goal-reaching actor on the advantage -c(s, a) - d(s', g) + d(s, g) in PPO's clipped
# surrogate (QRL's own actor goes through a learned dynamics model). No constraint, no env reward, no planner.
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: qrl
gamma: 0.99
hidden: 128
actor_lr: 3.0e-4
ppo_epochs: 10
clip_epsilon: 0.2
use_embedding: false
quasimetric_baseline: false
shaping: false
route: none
