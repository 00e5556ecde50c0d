# Slurm via submitit (pip install "quasinav[cluster]"): quasinav-train -m hydra/launcher=slurm ...
defaults:
  - submitit_slurm
timeout_min: 240
cpus_per_task: 8
mem_gb: 32
nodes: 1
tasks_per_node: 1
