# The fast batched torch twin (kinematic); headline numbers are evaluated in PyBullet.
backend: twin
num_envs: 16
max_steps: 600
physics_hz: 120
control_hz: 10
device: cpu
