"""Build the agent's env: a backend (PyBullet or twin) with the feature and input transforms."""

from __future__ import annotations

from torchrl.envs import Compose, TransformedEnv

import quasinav.envs
from quasinav.transforms import TerrainFeatures
from quasinav.transforms.agent_inputs import PolicyObservation, QuasimetricInputs

__all__ = ["make_env", "env_settings", "BACKENDS"]

# backend name -> env class name in quasinav.envs (looked up when used, so the twin never imports PyBullet)
BACKENDS = {"pybullet": "HuskyTerrainEnv", "twin": "TwinTerrainEnv"}


def make_env(backend: str, scenarios, num_envs: int, seed: int, *, max_steps: int, device: str = "cpu",
             qm_inputs: str = "position", **settings) -> TransformedEnv:
    """``backend`` env over ``scenarios`` (a Scenario or a list) with f(s), ``observation`` and ``qm_state/qm_goal``
    (of ``qm_inputs``, :mod:`quasinav.transforms.quasimetric_state`)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {sorted(BACKENDS)}")
    kwargs = dict(device=device) if backend == "twin" else {}
    env_class = getattr(quasinav.envs, BACKENDS[backend])
    base = env_class(scenarios, num_envs, seed, max_steps=max_steps, **kwargs, **settings)
    features = TerrainFeatures(base.patch_resolution)
    inputs = QuasimetricInputs(inputs=qm_inputs, scenarios=base.maps.scenarios)
    return TransformedEnv(base, Compose(features, PolicyObservation(), inputs))


def env_settings(env_cfg, backend: str) -> dict:
    """Backend keyword settings from the ``env`` config node."""
    settings = dict(control_dt=1.0 / env_cfg.control_hz, goal_bonus=env_cfg.goal_bonus,
                    progress_weight=env_cfg.progress_weight, failure_penalty=env_cfg.failure_penalty)
    if backend == "pybullet":
        settings["physics_hz"] = float(env_cfg.physics_hz)
    return settings
