# TERP-style (a re-implementation of Weerakoon et al., ICRA 2022; quasinav.agent.algorithms.terp_style): DDPG on a
# replay buffer, a CBAM-attention encoder of the onboard elevation patch, TERP's reward (its relative weights, times
# terp_reward_scale). TERP has no constraint, so tightening is none (and must be).
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: terp_style
route: none  # TERP's planner (a search over its attention-weighted elevation map) is out of scope
pursuit_prior: false  # TERP has no pursuit prior: the policy drives to the goal itself
use_embedding: false
quasimetric_baseline: false
shaping: false  # the reward is TERP's own (written to shaped_reward); no quasimetric shaping on top
gamma: 0.99
hidden: 128
actor_lr: 1.0e-4  # DDPG's usual actor / critic rates (Lillicrap et al., 2016)
critic_lr: 1.0e-3  # the Q critic's (the shared state-value critic update is skipped)
minibatch_size: 128  # replayed transitions per gradient step
replay_size: 50000  # about ten iterations of 8 envs x 600 steps; saved whole in each checkpoint
utd_ratio: 0.02  # gradient steps per new transition: ~300 per main-job iteration (32 envs x <= 600 steps), ~12 s on
                 # this 2-core CPU (0.25 would be ~50 min per main-job run); raise it where compute allows
target_tau: 0.005  # Polyak rate of the target actor and critic
exploration_std: 0.3  # fixed pre-tanh std of the exploration noise while collecting
terp_reward_scale: 0.01  # full-speed progress (0.1 m per 0.1 s step) earns 1.2 per step; goal / crash +-5
terp_patch_spacing: 0.25  # m between elevation_patch samples (the map resolution of every scenario)
