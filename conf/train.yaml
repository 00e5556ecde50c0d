# Primary config of quasinav-train. `_self_` comes first so group files (ablations!) override it.
defaults:
  - train_schema
  - _self_
  - scenario: hill
  - env: twin
  - tightening: pi  # before algo: the baselines' algo files override it
  - algo: quasinav
  - quasimetric: iqe
  - ablation: full
  - logger: csv
  - optional experiment: null

seed: 0
threads: 1
iterations: 50
checkpoint_every: 5
resume: null
ablation: ${hydra:runtime.choices.ablation}

hydra:
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [seed]
  run:
    dir: outputs/runs/${hydra:runtime.choices.scenario}/${hydra:runtime.choices.algo}-${hydra:runtime.choices.ablation}/seed${seed}/${now:%Y%m%d-%H%M%S}
  sweep:
    dir: outputs/sweeps/${experiment}/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.scenario}_${hydra:runtime.choices.algo}-${hydra:runtime.choices.ablation}_seed${seed}
