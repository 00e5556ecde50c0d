# Primary config of quasinav-eval: evaluate a trained run directory on held-out terrains. The run's own
# eval settings (its config.yaml) are the defaults; the eval.* overrides given replace them.
defaults:
  - eval_schema
  - _self_
  - override hydra/help: eval

run_dir: ???

hydra:
  callbacks:
    preflight:
      _target_: quasinav.cli.preflight.Preflight
  job:
    chdir: false
  run:
    dir: ${run_dir}/eval/${now:%Y%m%d-%H%M%S}
