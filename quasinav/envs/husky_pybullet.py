"""`HuskyTerrainEnv`: the PyBullet backend of :class:`~quasinav.envs.base.TerrainNavEnv`.

One env object with ``batch_size=[N]`` owns N :class:`~quasinav.envs.husky_world.HuskyWorld` clients
(PyBullet DIRECT) and steps them in turn. Clients in one process do not add throughput; to use several
cores, spread clients over worker processes (one client per process), e.g. with
:func:`make_parallel_husky_env`, which pays only with free cores (``import torchrl`` sets the ``spawn``
start method, so each worker re-imports torchrl: ~20 s of start-up on 2 cores).

Example:
    >>> from torchrl.envs.utils import check_env_specs
    >>> env = HuskyTerrainEnv("hill", num_envs=2, seed=0, max_steps=5)
    >>> check_env_specs(env)
    >>> env.rollout(3)["next", "energy"].shape
    torch.Size([2, 3, 1])
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import ParallelEnv

from quasinav.envs.base import TerrainNavEnv
from quasinav.envs.husky_world import STATE_COLUMNS, HuskyWorld, PhysicsSettings, wheel_offsets
from quasinav.envs.settings import EnvSettings, split_overrides

__all__ = ["HuskyTerrainEnv", "make_parallel_husky_env"]


def _state_td(rows: list[list[float]]) -> TensorDict:
    a = torch.tensor(rows, dtype=torch.float32).reshape(-1, len(STATE_COLUMNS))
    col = STATE_COLUMNS.index
    return TensorDict._new_unsafe(  # the columns of one fresh tensor: no checks needed (torchrl's envs do the same)
        {
            "position": a[:, 0:3], "yaw": a[:, col("yaw")], "pitch": a[:, col("pitch")], "roll": a[:, col("roll")],
            "up_z": a[:, col("up_z")], "velocity": a[:, 7:10], "wheel_energy": a[:, col("wheel_energy")],
        },
        batch_size=[a.shape[0]], device=a.device,
    )


class HuskyTerrainEnv(TerrainNavEnv):
    """The Clearpath Husky on a scenario's heightfield in PyBullet, as a batched TorchRL env.

    Args:
        scenario: a scenario name, a ``Scenario`` or a sequence of them (see :class:`TerrainNavEnv`).
        num_envs: N PyBullet clients in this process.
        seed: seeds the episode draws; with a name, also the maps' seeds.
        num_maps: with a scenario name, the number of seeded maps episodes are drawn from.
        **settings: fields of :class:`~quasinav.envs.settings.EnvSettings` or
            :class:`~quasinav.envs.husky_world.PhysicsSettings`, by name.

    Besides the base keys it writes ``wheel_energy`` (J): the positive mechanical work of the four wheel
    motors, sum over physics steps of max(0, tau * omega) * dt, a physics cross-check of ``energy``.
    """

    backend_extra_keys = ("wheel_energy",)

    def __init__(self, scenario, num_envs: int = 1, seed: int = 0, *, num_maps: int = 1, **settings):
        env_settings, physics = split_overrides(settings, EnvSettings, PhysicsSettings)
        self.physics = physics
        self._worlds: list[HuskyWorld] = []
        super().__init__(scenario, num_envs, seed, env_settings, num_maps, device="cpu")
        self._worlds = [HuskyWorld(self.maps, physics, self.settings.control_dt, self.robot) for _ in range(num_envs)]
        self._wheel_forward, self._wheel_left = torch.as_tensor(wheel_offsets(self.robot)).T.contiguous()

    @property
    def worlds(self) -> list[HuskyWorld]:
        """The PyBullet worlds, one per env (for camera images and physics probes)."""
        return self._worlds

    def _backend_reset(self, env_ids, poses, map_ids):
        mu, crr = self._wheel_soil(poses[:, :2], poses[:, 3], map_ids)
        rows = [self._worlds[i].reset(pose.tolist(), int(k), m, c)
                for i, pose, k, m, c in zip(env_ids.tolist(), poses, map_ids, mu, crr)]
        return _state_td(rows)

    def _wheel_soil(self, xy, yaw, map_ids) -> tuple[list, list]:
        """Friction and (grain-scaled) rolling resistance under each wheel of robots at ``xy``, ``yaw``: nested
        lists (k, 4) of floats, what :meth:`HuskyWorld.set_soil` takes."""
        c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        a, b = self._wheel_forward, self._wheel_left
        wheels = xy[:, None, :] + torch.stack([c * a - s * b, s * a + c * b], dim=-1)  # (k, 4, 2)
        ids = map_ids[:, None].expand(-1, 4)
        cells = self.maps.index(wheels, ids)
        mu = self.maps.cell("friction", index=cells)
        crr = self.maps.effective_crr(wheels, yaw[:, None].expand(-1, 4), ids, cells)
        return mu.tolist(), crr.tolist()

    def _backend_step(self, commands):
        st = self._state
        mu, crr = self._wheel_soil(st["position"][:, :2], st["yaw"], self._map_ids)
        rows = []
        for world, (v, w), m, c in zip(self._worlds, commands.tolist(), mu, crr):
            world.set_soil(m, c)
            rows.append(world.step(v, w))
        return _state_td(rows)

    def _backend_close(self) -> None:
        for world in self._worlds:
            world.close()
        self._worlds = []

    def camera_image(self, env_index: int = 0, width: int = 320, height: int = 240) -> np.ndarray:
        """RGB chase-camera image ``(height, width, 3)`` uint8 of env ``env_index``."""
        return self._worlds[env_index].camera_image(width, height)


def _make_husky_env(scenario, num_envs, seed, settings):
    return HuskyTerrainEnv(scenario, num_envs, seed, **settings)


def make_parallel_husky_env(scenario, num_workers: int, envs_per_worker: int = 1, seed: int = 0,
                            **settings) -> ParallelEnv:
    """A ``ParallelEnv`` of ``num_workers`` processes, each owning ``envs_per_worker`` PyBullet clients.

    The batch shape is ``[num_workers, envs_per_worker]``; ``scenario`` must be picklable (a name is).
    Every worker starts from ``seed``: call ``env.set_seed(seed)`` to give the workers distinct derived seeds.
    Call it under ``if __name__ == "__main__":``. Pays only with free cores.

    Example (not run here: ~20 s of worker start-up)::

        env = make_parallel_husky_env("hill", num_workers=2, envs_per_worker=2, max_steps=600)
        env.set_seed(0)
        rollout = env.rollout(100)  # batch [2, 2, 100]
    """
    factory = functools.partial(_make_husky_env, scenario, envs_per_worker, seed, settings)
    return ParallelEnv(num_workers, factory)
