# Primary config of quasinav-eval: evaluate a trained run directory on held-out terrains.
defaults:
  - eval_schema
  - _self_

run_dir: ???

hydra:
  job:
    chdir: false
  run:
    dir: ${run_dir}/eval/${now:%Y%m%d-%H%M%S}
