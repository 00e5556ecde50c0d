"""`QuasiNavGymEnv`: a single :class:`~quasinav.envs.HuskyTerrainEnv` behind the gymnasium API.

This module imports no pybullet (the env class loads on construction), so registering the ids is free.

Registered as ``QuasiNav/Undulating-v0``, ``QuasiNav/Hill-v0`` and ``QuasiNav/Directional-v0`` (the env's
own ``max_steps`` truncates; no extra ``TimeLimit``). Observations are a ``Dict`` of the raw keys; ``info``
holds ``cost``, ``unsafe``, ``energy``, ``wheel_energy``, ``paper_reward``, ``success`` and
``failure_reason`` as numpy scalars.

Example:
    >>> import gymnasium, quasinav.envs
    >>> env = gymnasium.make("QuasiNav/Hill-v0", max_steps=3)
    >>> obs, info = env.reset(seed=0)
    >>> obs["goal_vector"].shape, float(info["cost"])
    ((3,), 0.0)
"""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from quasinav.terrain import SOILS

__all__ = ["QuasiNavGymEnv", "OBSERVATION_KEYS", "INFO_KEYS", "register_envs"]

OBSERVATION_KEYS = ("pose", "velocity", "attitude", "goal_vector", "elevation_patch", "class_patch",
                    "obstacle_patch", "heading_history", "stride_history")
INFO_KEYS = ("cost", "unsafe", "energy", "wheel_energy", "paper_reward", "success", "failure_reason")
GYM_IDS = {"QuasiNav/Undulating-v0": "undulating", "QuasiNav/Hill-v0": "hill", "QuasiNav/Directional-v0": "directional"}


def _space(key: str, shape) -> spaces.Box:
    if key == "class_patch":
        return spaces.Box(0, len(SOILS) - 1, shape, np.int64)
    if key == "obstacle_patch":
        return spaces.Box(0.0, 1.0, shape, np.float32)
    return spaces.Box(-np.inf, np.inf, shape, np.float32)


class QuasiNavGymEnv(gymnasium.Env):
    """gymnasium view of ``HuskyTerrainEnv(scenario, num_envs=1, seed, **settings)``; ``render()`` gives the camera."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario="hill", seed: int = 0, render_mode: str | None = None, **settings):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        from quasinav.envs.husky_pybullet import HuskyTerrainEnv  # here, not at the top: registering needs no pybullet

        self.env = HuskyTerrainEnv(scenario, num_envs=1, seed=seed, **settings)
        spec = self.env.observation_spec
        self.observation_space = spaces.Dict({k: _space(k, tuple(spec[k].shape[1:])) for k in OBSERVATION_KEYS})
        box = self.env.action_spec.space
        self.action_space = spaces.Box(box.low[0].numpy(), box.high[0].numpy(), (2,), np.float32)
        self._td = None

    @staticmethod
    def _unpack(td):
        obs = {k: td[k][0].numpy().astype(np.int64 if k == "class_patch" else np.float32) for k in OBSERVATION_KEYS}
        info = {k: td[k][0, 0].numpy().copy() for k in INFO_KEYS}
        return obs, info

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.set_seed(seed)
        self._td = self.env.reset()
        return self._unpack(self._td)

    def step(self, action):
        td = self._td.clone()
        td["action"] = torch.as_tensor(np.asarray(action, np.float32)).reshape(1, 2)
        self._td = self.env.step(td)["next"]
        obs, info = self._unpack(self._td)
        return (obs, float(self._td["reward"][0, 0]), bool(self._td["terminated"][0, 0]),
                bool(self._td["truncated"][0, 0]), info)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.env.camera_image()
        return None

    def close(self):
        if not self.env.is_closed:
            self.env.close()


def register_envs() -> None:
    """Register the three gymnasium ids (idempotent)."""
    for gym_id, scenario in GYM_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(gym_id, entry_point="quasinav.envs.gym_env:QuasiNavGymEnv",
                               kwargs={"scenario": scenario})
