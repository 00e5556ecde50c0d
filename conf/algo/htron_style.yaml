# HTRON-style heavy-tailed REINFORCE (a re-implementation of Weerakoon et al., CoRL 2022, which has no public
# code; quasinav.agent.algorithms.htron_style). Choices the paper does not give us, made here:
#   policy  Student-t (df = student_t_df; 1 = Cauchy) through tanh onto the action box, as a residual on the
#           pure-pursuit prior (pursuit_prior: true, like the other baselines): heavy tails around pursuit
#   reward  sparse: +1 at the goal, -1 when the episode ends otherwise (failure *or* timeout), 0 otherwise
#   update  REINFORCE on Monte-Carlo returns minus the batch-mean return, Adam (the adaptive step),
#           gradient norm clipped; no critic, no constraint, so tightening is none (and must be).
defaults:
  - _self_
  - override /tightening@_global_.tightening: none
name: htron_style
gamma: 0.99  # the Monte-Carlo return's discount
hidden: 128
actor_lr: 1.0e-3  # Adam; one step per batch, so larger than PPO's 3e-4 (ten epochs of minibatches)
student_t_df: 1.0  # tail index: 1 (Cauchy, heaviest) or 2
reinforce_steps: 1  # Adam steps per iteration on the whole batch
reinforce_max_grad_norm: 1.0
pursuit_prior: true
route: none
use_embedding: false
quasimetric_baseline: false
shaping: false
