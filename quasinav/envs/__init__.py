"""QuasiNav environments: the backend-agnostic TorchRL base, the PyBullet Husky and torch twin backends, helpers.

Importing this package registers the gymnasium ids ``QuasiNav/Undulating-v0``, ``QuasiNav/Hill-v0`` and
``QuasiNav/Directional-v0``.
"""

from quasinav.envs.base import STATE_KEYS, TerrainNavEnv
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.envs.gym_env import QuasiNavGymEnv, register_envs
from quasinav.envs.husky_pybullet import HuskyTerrainEnv, make_parallel_husky_env
from quasinav.envs.husky_world import HuskyWorld, PhysicsSettings
from quasinav.envs.kinematics import TwinConstants
from quasinav.envs.map_stack import MapStack
from quasinav.envs.sensing import EgocentricPatch
from quasinav.envs.settings import EnvSettings
from quasinav.envs.twin import TwinTerrainEnv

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
