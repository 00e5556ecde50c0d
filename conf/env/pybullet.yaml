# The PyBullet Husky (physics reference). workers > 0 spreads clients over processes.
backend: pybullet
num_envs: 4
max_steps: 600
physics_hz: 120
control_hz: 10
device: cpu
