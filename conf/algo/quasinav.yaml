# QuasiNav: CPO + adaptive tightening + an online quasimetric (features, value baseline, shaping).
name: quasinav
gamma: 0.99
gae_lambda: 0.95
cost_limit: 0.02
target_kl: 0.01
hidden: 128
critic_lr: 1.0e-3
critic_epochs: 10
use_embedding: true
quasimetric_baseline: true
shaping: true
route: learned
