# quasinav-train --help
app_name: quasinav-train
header: |
  quasinav-train: train one QuasiNav run, or with -m a sweep of runs, from conf/train.yaml.
  A run writes outputs/runs/<scenario>/<algo>-<ablation>/seed<seed>/<time>/ (config.yaml, metrics.csv,
  checkpoints/latest.pt, eval.json, eval_trajectory.png, train.log); a sweep writes one such folder per job
  under outputs/sweeps/<experiment>/<time>/, named by its overrides. Every job's config is checked before
  anything is written. resume=<run dir> continues a run in its own folder from its own config.yaml; only
  iterations, checkpoint_every, logger, eval.* and threads may be overridden then.
footer: |
  Every key with its value: quasinav-train --cfg job [overrides]. Hydra's own flags: quasinav-train --hydra-help.
template: |
  ${hydra.help.header}
  == Config groups (group=option) ==
  $APP_CONFIG_GROUPS

  hydra/launcher: local (joblib: 2 jobs at a time on this machine; pip install "quasinav[sweep]"),
                  slurm (submitit; pip install "quasinav[cluster]");
                  without one, the jobs of a sweep run one after another.

  == Examples ==
    quasinav-train experiment=smoke                                  # a run of a few seconds
    quasinav-train -m experiment=smoke tightening=none,ucb seed=0,1  # 4 runs, one after another
    quasinav-train -m sweep=ablations hydra/launcher=local           # a committed grid, 2 jobs at a time

  == Config (the defaults; override any key with key=value) ==
  $CONFIG
  ${hydra.help.footer}
