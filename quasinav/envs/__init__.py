"""QuasiNav environments: the backend-agnostic TorchRL base, the PyBullet Husky and torch twin backends, helpers.

Importing this package registers the gymnasium ids ``QuasiNav/Undulating-v0``, ``QuasiNav/Hill-v0`` and
``QuasiNav/Directional-v0``. The PyBullet-backed names (``HuskyTerrainEnv``, ``make_parallel_husky_env``,
``HuskyWorld``, ``PhysicsSettings``) load on first use (PEP 562), so twin-only code never imports pybullet.

Example:
    >>> import sys, quasinav.envs
    >>> from quasinav.envs import HuskyTerrainEnv
    >>> "pybullet" in sys.modules
    True
"""

import importlib

from quasinav.envs.base import STATE_KEYS, TerrainNavEnv
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.envs.gym_env import QuasiNavGymEnv, register_envs
from quasinav.envs.kinematics import TwinConstants
from quasinav.envs.map_stack import MapStack
from quasinav.envs.sensing import EgocentricPatch
from quasinav.envs.settings import EnvSettings
from quasinav.envs.twin import TwinTerrainEnv

_PYBULLET_NAMES = {
    "HuskyTerrainEnv": "quasinav.envs.husky_pybullet",
    "make_parallel_husky_env": "quasinav.envs.husky_pybullet",
    "HuskyWorld": "quasinav.envs.husky_world",
    "PhysicsSettings": "quasinav.envs.husky_world",
}

register_envs()

__all__ = [
    "STATE_KEYS",
    "TerrainNavEnv",
    "HuskyTerrainEnv",
    "TwinTerrainEnv",
    "TwinConstants",
    "OraclePursuitPolicy",
    "make_parallel_husky_env",
    "HuskyWorld",
    "PhysicsSettings",
    "MapStack",
    "EgocentricPatch",
    "EnvSettings",
    "QuasiNavGymEnv",
    "register_envs",
]


def __getattr__(name: str):
    if name not in _PYBULLET_NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_PYBULLET_NAMES[name]), name)
    globals()[name] = value  # later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
