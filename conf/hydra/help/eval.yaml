# quasinav-eval --help (no $APP_CONFIG_GROUPS: the training groups share conf/, and quasinav-eval takes none)
app_name: quasinav-eval
template: |
  quasinav-eval: evaluate a trained run's latest checkpoint on the held-out episodes (fixed map seeds and
  start/goal pairs, deterministic policy). It starts from the run's own settings (its config.yaml, eval
  included), applies the eval.* overrides given, writes <run_dir>/eval/<time>/eval.json and
  eval_trajectory.png, and prints the metrics and where it wrote them. quasinav-aggregate uses the latest
  evaluation of each run.

  == Keys ==
    run_dir          (required) a quasinav-train run directory: config.yaml and checkpoints/latest.pt
    eval.backend     pybullet or twin
    eval.episodes    how many held-out episodes (map seeds scenario.eval_map_offset + k)
    eval.max_steps   control steps per episode before it is cut off
    eval.seed        seed of the held-out start/goal draws
    eval.workers     evaluation processes (null: the cores this process may use; 1: in-process)
    eval.episode_timeout_s  wall-clock limit of one episode in a worker (a hung worker is killed, the others go on)

  == Examples ==
    quasinav-eval run_dir=outputs/runs/hill/quasinav-full/seed0/<time>                   # the run's own eval settings
    quasinav-eval run_dir=outputs/runs/hill/quasinav-full/seed0/<time> eval.episodes=20  # more episodes
    quasinav-eval run_dir=outputs/runs/hill/quasinav-full/seed0/<time> eval.backend=twin eval.max_steps=600

  Every eval key with the schema's default (a run's config.yaml replaces those): quasinav-eval --cfg job.
  Hydra's own flags: quasinav-eval --hydra-help.
