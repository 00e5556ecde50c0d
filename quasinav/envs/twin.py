"""`TwinTerrainEnv`: the batched pure-torch kinematic backend of :class:`~quasinav.envs.base.TerrainNavEnv`.

Same maps, sensing, costs, energy, safety rules, observation keys and episodes as
:class:`~quasinav.envs.husky_pybullet.HuskyTerrainEnv` (all of it lives in the base); only the dynamics
differ: the kinematic Husky of :mod:`quasinav.envs.kinematics`, stepped for all N envs at once on the
env's device (cpu or cuda). Every map query gathers from the stacked maps by each env's map index.

What the twin does **not** model: contact dynamics (the chassis rests on the plane through its four
wheel contact points; no bouncing, no suspension, no wheel lift-off), wheel slip detail (no skid-steer
scrub, so no drift of the turning centre; slip only as the friction cap of
:func:`~quasinav.envs.kinematics.traction_accel`), the yaw-rate controller's transients beyond a
first-order lag, and rock contact beyond a kinematic rule: a move that would make the body's outline
rectangle overlap a rock is refused and the robot stops (no pushing, scraping or sliding along it). It
writes no ``wheel_energy``: ``energy`` is the shared analytic model in both backends.

Example:
    >>> from torchrl.envs.utils import check_env_specs
    >>> env = TwinTerrainEnv("hill", num_envs=4, seed=0, max_steps=5)
    >>> check_env_specs(env)
    >>> env.rollout(3)["next", "energy"].shape
    torch.Size([4, 3, 1])
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict

from quasinav.costs import EnergyConfig
from quasinav.envs.base import TerrainNavEnv
from quasinav.envs.kinematics import TwinConstants, contact_attitude, lag_step, traction_accel
from quasinav.envs.settings import EnvSettings, split_overrides

__all__ = ["TwinTerrainEnv"]


class TwinTerrainEnv(TerrainNavEnv):
    """The kinematic Husky twin on a scenario's maps, batched over ``num_envs`` on ``device``.

    Args:
        scenario: a scenario name, a ``Scenario`` or a sequence of them (see :class:`TerrainNavEnv`).
        num_envs: batch size N.
        seed: seeds the episode draws; with a name, also the maps' seeds.
        num_maps: with a scenario name, the number of seeded maps episodes are drawn from.
        device: torch device of every tensor (maps included).
        constants: :class:`~quasinav.envs.kinematics.TwinConstants` (default: the calibrated ones).
        **settings: fields of :class:`~quasinav.envs.settings.EnvSettings`, by name.
    """

    def __init__(self, scenario, num_envs: int = 1, seed: int = 0, *, num_maps: int = 1,
                 device: torch.device | str = "cpu", constants: TwinConstants | None = None, **settings):
        (env_settings,) = split_overrides(settings, EnvSettings)
        self.constants = constants or TwinConstants()
        super().__init__(scenario, num_envs, seed, env_settings, num_maps, device=device)
        a, b = self.robot.wheelbase / 2, self.robot.track / 2
        self._wheels = torch.tensor([[a, b], [a, -b], [-a, b], [-a, -b]], device=self.device)  # FL, FR, RL, RR
        self._outline = (self.constants.half_length, self.constants.half_width)
        rocks = [torch.as_tensor(sc.terrain.obstacles, dtype=torch.float32) for sc in self.maps.scenarios]
        m = max(1, max(len(r) for r in rocks))
        self._rocks = torch.zeros(len(rocks), m, 3, device=self.device)  # (K, M, 3) x, y, radius; radius 0 = none
        for k, r in enumerate(rocks):
            self._rocks[k, :len(r)] = r.to(self.device)
        self._g = EnergyConfig().g
        c = self.constants
        self._tip = tuple(math.radians(d) for d in (c.tip_pitch_up_deg, c.tip_pitch_down_deg, c.tip_roll_deg))

    def _wheel_points(self, xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """World (x, y) ``(N, 4, 2)`` of the wheel contact points."""
        c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        a, b = self._wheels[:, 0], self._wheels[:, 1]
        return torch.stack([xy[:, :1] + c * a - s * b, xy[:, 1:] + s * a + c * b], dim=-1)

    def _rock_overlap(self, xy: torch.Tensor, yaw: torch.Tensor, rocks: torch.Tensor) -> torch.Tensor:
        """Overlap depth ``(N, M)`` (m, > 0: overlapping) of the body's outline rectangle at ``xy``, ``yaw``
        with each rock ``(N, M, 3)``."""
        d = rocks[..., :2] - xy[:, None]
        c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        (a, b), forward, left = self._outline, c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
        gap = torch.stack([forward - forward.clamp(-a, a), left - left.clamp(-b, b)], dim=-1).norm(dim=-1)
        return rocks[..., 2] - gap

    def _into_rock(self, xy, xy1, yaw1, map_ids) -> torch.Tensor:
        """Whether the move ``xy -> xy1`` (heading ``yaw1``) makes the body's outline overlap a rock of its map."""
        rocks = self._rocks[map_ids]  # (N, M, 3): the few obstacles of each env's map
        clear = (self._rock_overlap(xy, yaw1, rocks) <= 0).all(-1)
        return clear & (self._rock_overlap(xy1, yaw1, rocks) > 0).any(-1)

    def _pose_state(self, xy, yaw, velocity, map_ids, tipped) -> TensorDict:
        """The state TensorDict of robots at ``xy (k, 2)``, ``yaw (k,)``, resting on their wheels."""
        ids4 = map_ids[:, None].expand(-1, 4)
        z, pitch, roll, up_z = contact_attitude(self.maps.height(self._wheel_points(xy, yaw), ids4),
                                                self.robot.wheelbase, self.robot.track)
        up, down, side = self._tip
        tipped = tipped | (pitch > up) | (pitch < -down) | (roll.abs() > side)
        return TensorDict(
            {
                "position": torch.cat([xy, z[:, None]], dim=-1), "yaw": yaw, "pitch": pitch, "roll": roll,
                "up_z": torch.where(tipped, -up_z, up_z), "velocity": velocity,
            },
            batch_size=[xy.shape[0]],
        )

    def _backend_reset(self, env_ids, poses, map_ids):
        k = env_ids.shape[0]
        return self._pose_state(poses[:, :2], poses[:, 3], torch.zeros(k, 3, device=self.device), map_ids,
                                torch.zeros(k, dtype=torch.bool, device=self.device))

    def _backend_step(self, commands):
        st, ids, c, dt, g = self._state, self._map_ids, self.constants, self.settings.control_dt, self._g
        xy, yaw, vel = st["position"][:, :2], st["yaw"], st["velocity"]
        tipped = st["up_z"] < 0
        upright = (~tipped).float()
        ids4 = ids[:, None].expand(-1, 4)
        mu = self.maps.cell("friction", self._wheel_points(xy, yaw), ids4).mean(-1)
        grip = c.traction_scale * mu * g * st["up_z"].clamp(min=0.0)
        v0, lateral0, w0 = vel.unbind(-1)
        _, accel = lag_step(v0, commands[:, 0], c.tau_v, c.accel_max, dt)
        v1 = v0 + traction_accel(accel, -g * torch.sin(st["pitch"]), grip) * dt
        lateral1 = lateral0 + traction_accel(-lateral0 / dt, -g * torch.sin(st["roll"]), grip) * dt
        w1, _ = lag_step(w0, commands[:, 1], c.tau_omega, c.yaw_accel_max, dt)
        v1, lateral1, w1 = v1 * upright, lateral1 * upright, w1 * upright
        turn = 0.5 * (w0 + w1) * dt
        forward = 0.5 * (v0 + v1) * torch.cos(st["pitch"]) * dt
        left = 0.5 * (lateral0 + lateral1) * torch.cos(st["roll"]) * dt
        ch, sh = torch.cos(yaw + turn / 2), torch.sin(yaw + turn / 2)
        xy1 = xy + torch.stack([ch * forward - sh * left, sh * forward + ch * left], dim=-1)
        yaw1 = torch.atan2(torch.sin(yaw + turn), torch.cos(yaw + turn))
        # a move into a rock is refused: the robot stops where it was (turning stays free)
        free = (~self._into_rock(xy, xy1, yaw1, ids)).float()
        xy1 = xy + (xy1 - xy) * free[:, None]
        velocity = torch.stack([v1 * free, lateral1 * free, w1], dim=-1)
        return self._pose_state(xy1, yaw1, velocity, ids, tipped)
