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
  - experiment: null
  - sweep: null  # a committed grid (conf/sweep/): quasinav-train -m sweep=ablations
  - override hydra/help: train

seed: 0
threads: 1
iterations: 50
checkpoint_every: 5
resume: null
ablation: ${hydra:runtime.choices.ablation}

hydra:
  # checks every job's config before any directory is made; resume=<run> continues in the run's directory
  callbacks:
    preflight:
      _target_: quasinav.cli.preflight.Preflight
  job:
    chdir: false
    config:
      override_dirname:  # key-value+key-value: no '=' or ',', so the folder can be passed as run_dir=/resume=
        kv_sep: "-"
        item_sep: "+"
        exclude_keys: [seed, scenario, sweep]
  run:
    dir: outputs/runs/${hydra:runtime.choices.scenario}/${hydra:runtime.choices.algo}-${hydra:runtime.choices.ablation}/seed${seed}/${now:%Y%m%d-%H%M%S}
  sweep:
    dir: outputs/sweeps/${experiment}/${now:%Y%m%d-%H%M%S}
    # job number, scenario, every other override but the seed, and the seed: 3_hill_tightening-ucb_seed1
    subdir: ${hydra.job.num}_${hydra:runtime.choices.scenario}_${hydra.job.override_dirname}_seed${seed}
