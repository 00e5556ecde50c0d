# Ray (pip install hydra-ray-launcher in a separate env: it pins cloudpickle<3).
defaults:
  - ray
