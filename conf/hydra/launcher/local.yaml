# Local parallel jobs (processes) via joblib: quasinav-train -m hydra/launcher=local ...
defaults:
  - joblib
n_jobs: 2
