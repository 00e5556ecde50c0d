"""QuasiNav: asymmetric cost-aware, safe navigation with constrained quasimetric RL."""

__version__ = "0.1.0"
