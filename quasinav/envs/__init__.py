"""QuasiNav environments: the backend-agnostic TorchRL base, the PyBullet Husky and torch twin backends, helpers.

Importing this package registers the gymnasium ids ``QuasiNav/Undulating-v0``, ``QuasiNav/Hill-v0`` and
``QuasiNav/Directional-v0``.
"""

from quasinav.envs.analytic import plane_scenario
from quasinav.envs.base import STATE_KEYS, TerrainNavEnv
from quasinav.envs.controllers import OraclePursuitPolicy
from quasinav.envs.gym_env import QuasiNavGymEnv, register_envs
from quasinav.envs.husky_pybullet import HuskyTerrainEnv, make_parallel_husky_env
from quasinav.envs.husky_world import HuskyWorld, PhysicsSettings
from quasinav.envs.kinematics import TwinConstants
from quasinav.envs.map_stack import MapStack
from quasinav.envs.render import plot_trajectory, save_trajectory_png, trajectory_image
from quasinav.envs.sensing import EgocentricPatch
from quasinav.envs.settings import EnvSettings
from quasinav.envs.sim_to_sim import scripted_episode_metrics
from quasinav.envs.twin import TwinTerrainEnv

register_envs()

__all__ = [
    "STATE_KEYS",
    "TerrainNavEnv",
    "HuskyTerrainEnv",
    "TwinTerrainEnv",
    "TwinConstants",
    "OraclePursuitPolicy",
    "scripted_episode_metrics",
    "make_parallel_husky_env",
    "HuskyWorld",
    "PhysicsSettings",
    "MapStack",
    "EgocentricPatch",
    "EnvSettings",
    "QuasiNavGymEnv",
    "register_envs",
    "plane_scenario",
    "plot_trajectory",
    "save_trajectory_png",
    "trajectory_image",
]
