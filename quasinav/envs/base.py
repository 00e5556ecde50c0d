"""`TerrainNavEnv`: the backend-agnostic TorchRL env of QuasiNav (specs, sensing, costs, episodes).

A backend only writes dynamics. It subclasses :class:`TerrainNavEnv` and implements

* ``_backend_reset(env_ids, poses, map_ids) -> TensorDict``: place robots ``env_ids`` (k,) at rest at
  ``poses`` (k, 4) = (x, y, ground z, yaw) on maps ``map_ids`` (k,) of ``self.maps``; return their state;
* ``_backend_step(commands) -> TensorDict``: advance every env by ``settings.control_dt`` under the clipped
  (v, omega) commands (N, 2); return the realised state of all N envs;
* optionally ``backend_extra_keys`` (names of extra float logs, e.g. ``"wheel_energy"``, returned in the
  state and written as (N, 1) observations) and ``_backend_close()``.

The state TensorDict (batch [k] or [N], float32) holds :data:`STATE_KEYS`: ``position`` (k, 3) world
x, y, z of the robot frame (on the ground); ``yaw``, ``pitch`` = asin(forward_z) (nose up > 0),
``roll`` = asin(left_z) (left side up > 0) and ``up_z`` (world z of the body's up axis), all (k,);
``velocity`` (k, 3) = body-frame (forward, lateral, yaw rate); plus each extra key as (k,).

Everything else is done here, once, for every backend: per-env map assignment from a
:class:`~quasinav.envs.map_stack.MapStack`, egocentric sensing, the scenario ``cost`` and paper reward
(:class:`~quasinav.costs.ScenarioCosts` on the realised motion), ``energy`` (J, the shared
:class:`~quasinav.costs.EnergyModel`), ``unsafe`` and failure reasons (:mod:`quasinav.costs.safety`),
goal handling, time limit, partial resets and seeding.

``cost`` and ``unsafe`` are observation keys (torchrl.md option B, like TorchRL's
``SafetyGymnasiumWrapper``): ``env.reward_key`` stays ``"reward"``, and GAE reads ``("next", "cost")``
with ``set_keys(reward="cost")``. They are zero after a reset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from quasinav.costs import EnergyModel, Failure, RobotConstants, Transition, failure_reason, is_unsafe
from quasinav.envs.map_stack import MapStack
from quasinav.envs.sensing import EgocentricPatch
from quasinav.envs.settings import EnvSettings
from quasinav.terrain import SOILS, Scenario, make_scenario

__all__ = ["TerrainNavEnv", "STATE_KEYS", "resolve_scenarios"]

STATE_KEYS = ("position", "yaw", "pitch", "roll", "up_z", "velocity")


def resolve_scenarios(scenario, seed: int, num_maps: int = 1) -> list[Scenario]:
    """A scenario name (maps from seeds ``seed .. seed + num_maps - 1``), a ``Scenario`` or a sequence of them."""
    if isinstance(scenario, str):
        return [make_scenario(scenario, seed + k) for k in range(num_maps)]
    if isinstance(scenario, Scenario):
        return [scenario]
    if isinstance(scenario, Sequence) and scenario and all(isinstance(s, Scenario) for s in scenario):
        return list(scenario)
    raise ValueError(f"scenario must be a name, a Scenario or a sequence of Scenarios, got {scenario!r}")


def _wrap(angle: torch.Tensor) -> torch.Tensor:
    return torch.atan2(torch.sin(angle), torch.cos(angle))


def _length(vectors: torch.Tensor) -> torch.Tensor:
    """Euclidean norm over the last dim: ``Tensor.norm``'s kernel without its Python dispatch layer."""
    return torch.linalg.vector_norm(vectors, dim=-1)


class TerrainNavEnv(EnvBase):
    """Batched goal-reaching on terrain maps; subclasses provide the robot dynamics (see the module docstring).

    Action: (v, omega) in ``Bounded([v_min, -omega_max], [v_max, omega_max])``; out-of-range values are
    clipped, NaN/inf raise ValueError. Observation keys (batch N first):

    * ``pose`` (4) x, y, z, yaw; ``velocity`` (3) body-frame forward, lateral (m/s), yaw rate (rad/s);
      ``attitude`` (3) roll, pitch, up_z; ``goal_vector`` (3) body-frame dx, dy to the goal and the ground
      height difference dz;
    * ``elevation_patch`` (P, P) ground height minus the ground under the robot, ``class_patch`` (P, P)
      soil indices, ``obstacle_patch`` (P, P) 0/1 -- the egocentric patch of :mod:`quasinav.envs.sensing`;
    * ``heading_history`` (H) yaw now and at the last H-1 steps, ``stride_history`` (H-1) metres per step;
    * per step (0 after a reset): ``cost`` (1) the scenario's traversal cost, ``unsafe`` (1) 0/1,
      ``energy`` (1) J of the analytic model, ``paper_reward`` (1), ``success`` (1, bool) and
      ``failure_reason`` (1, a :class:`~quasinav.costs.Failure` code), plus ``backend_extra_keys``.

    ``terminated`` = success or failure (off-map, flip, tip, roll, stuck); ``truncated`` = ``max_steps``
    reached. A failure on the goal step counts as a failure.

    Args:
        scenario: a scenario name, a :class:`~quasinav.terrain.Scenario` or a sequence of them (one kind,
            one grid); each episode draws its map uniformly from them.
        num_envs: batch size N (>= 1).
        seed: seeds start/goal/map draws; the same seed gives the same episodes.
        settings: :class:`~quasinav.envs.settings.EnvSettings`.
        num_maps: with a scenario name, how many seeded maps to generate.
    """

    backend_extra_keys: tuple[str, ...] = ()

    def __init__(
        self,
        scenario,
        num_envs: int = 1,
        seed: int = 0,
        settings: EnvSettings | None = None,
        num_maps: int = 1,
        device: torch.device | str = "cpu",
        robot: RobotConstants | None = None,
    ):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if num_maps < 1:
            raise ValueError(f"num_maps must be >= 1, got {num_maps!r}")
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.settings = settings or EnvSettings()
        self.robot = robot or RobotConstants()
        if not -self.robot.v_max <= self.settings.v_min < self.robot.v_max:
            raise ValueError(f"v_min={self.settings.v_min} must lie in [-v_max, v_max) = "
                             f"[{-self.robot.v_max}, {self.robot.v_max})")
        self.maps = MapStack(resolve_scenarios(scenario, seed, num_maps), device=self.device)
        first = self.maps.scenarios[0]
        self.kind, self.safety, self.costs = self.maps.kind, first.safety, first.costs
        self.energy_model = EnergyModel(robot=self.robot, validate=False)  # inputs: checked actions, finite state
        self.goal_radius = first.goal_radius
        self.edge_margin = first.params.margin if self.settings.edge_margin is None else self.settings.edge_margin
        spacing = self.settings.patch_resolution or self.maps.resolution
        self.patch = EgocentricPatch(self.settings.patch_size, spacing, device=self.device)
        self._stuck_steps = max(1, round(self.safety.stuck_time / self.settings.control_dt))
        self._make_specs()
        self._init_buffers()
        self._set_seed(seed)

    # ------------------------------------------------------------------ the backend interface
    def _backend_reset(self, env_ids: torch.Tensor, poses: torch.Tensor, map_ids: torch.Tensor) -> TensorDictBase:
        """Put robots ``env_ids`` (k,) at rest at ``poses`` (k, 4) = (x, y, ground z, yaw) on maps ``map_ids`` (k,).

        Returns their state: a TensorDict of batch [k] with :data:`STATE_KEYS` and ``backend_extra_keys``
        (extras 0 after a reset). Called with the rows to reset only; other envs must be left untouched.
        """
        raise NotImplementedError

    def _backend_step(self, commands: torch.Tensor) -> TensorDictBase:
        """Advance every env by ``settings.control_dt`` under ``commands`` (N, 2) = (v m/s, omega rad/s).

        The commands are finite and clipped to the action spec. Returns the realised state of all N envs
        (batch [N], as for :meth:`_backend_reset`; extras hold this step's values). The current maps are
        ``self.map_ids`` into ``self.maps``; the previous state is ``self._state``.
        """
        raise NotImplementedError

    def _backend_close(self) -> None:
        """Release backend resources (default: nothing)."""

    # ------------------------------------------------------------------ specs and buffers
    @property
    def patch_resolution(self) -> float:
        """Metres between egocentric patch samples (what the gradient features need)."""
        return self.patch.spacing

    def _make_specs(self) -> None:
        n, p, h = self.batch_size[0], self.settings.patch_size, self.settings.history
        dev, f32 = self.device, torch.float32
        lo = torch.tensor([self.settings.v_min, -self.robot.omega_max], device=dev).expand(n, 2)
        hi = torch.tensor([self.robot.v_max, self.robot.omega_max], device=dev).expand(n, 2)
        self.action_spec = Bounded(low=lo.clone(), high=hi.clone(), shape=(n, 2), dtype=f32, device=dev)
        self._action_bounds = (self.action_spec.space.low, self.action_spec.space.high)  # spec lookups are slow

        def unb(*shape):
            return Unbounded(shape=(n, *shape), dtype=f32, device=dev)

        self.observation_spec = Composite(
            pose=unb(4),  # x, y, z, yaw
            velocity=unb(3),  # forward, lateral (m/s), yaw rate (rad/s), body frame
            attitude=unb(3),  # roll, pitch, up_z
            goal_vector=unb(3),  # goal - robot: body-frame dx, dy and ground dz (m)
            elevation_patch=unb(p, p),
            class_patch=Categorical(len(SOILS), shape=(n, p, p), dtype=torch.long, device=dev),
            obstacle_patch=Bounded(0.0, 1.0, shape=(n, p, p), dtype=f32, device=dev),
            heading_history=unb(h),  # yaw now, one step ago, ...
            stride_history=unb(h - 1),  # horizontal metres of the last h-1 steps, newest first
            cost=unb(1),
            unsafe=Bounded(0.0, 1.0, shape=(n, 1), dtype=f32, device=dev),
            energy=unb(1),
            paper_reward=unb(1),
            success=Categorical(2, shape=(n, 1), dtype=torch.bool, device=dev),
            failure_reason=Categorical(len(Failure), shape=(n, 1), dtype=torch.long, device=dev),
            **{key: unb(1) for key in self.backend_extra_keys},
            shape=(n,),
            device=dev,
        )
        self.reward_spec = Composite(reward=unb(1), shape=(n,), device=dev)
        done = Categorical(2, shape=(n, 1), dtype=torch.bool, device=dev)
        self.done_spec = Composite(done=done, terminated=done.clone(), truncated=done.clone(), shape=(n,), device=dev)

    def _init_buffers(self) -> None:
        n, dev = self.batch_size[0], self.device
        zeros = torch.zeros(n, device=dev)
        self._state = TensorDict(
            {
                "position": torch.zeros(n, 3, device=dev),
                **{k: zeros.clone() for k in ("yaw", "pitch", "roll", "up_z", *self.backend_extra_keys)},
                "velocity": torch.zeros(n, 3, device=dev),
            },
            batch_size=[n],
        )
        self._map_ids = torch.zeros(n, dtype=torch.long, device=dev)
        self._goals = torch.zeros(n, 2, device=dev)
        self._goal_z = zeros.clone()  # ground height at the goal
        self._ground = zeros.clone()  # ground height under the robot
        self._steps = torch.zeros(n, dtype=torch.long, device=dev)
        self._speed = zeros.clone()
        self._trail = torch.zeros(n, self._stuck_steps + 1, 2, device=dev)
        self._headings = torch.zeros(n, self.settings.history, device=dev)
        self._strides = torch.zeros(n, self.settings.history - 1, device=dev)

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------ episodes
    def _draw_episode(self) -> tuple[int, tuple, tuple, float]:
        s = self.settings
        k = int(self._rng.integers(len(self.maps))) if len(self.maps) > 1 else 0
        sc = self.maps.scenarios[k]
        if s.random_start_goal:
            start, goal = sc.sample_start_goal(self._rng, s.min_start_goal_distance)
        else:
            start, goal = sc.start, sc.goal
        yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
        if s.start_yaw_noise > 0:
            yaw += float(self._rng.uniform(-s.start_yaw_noise, s.start_yaw_noise))
        return k, start, goal, yaw

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n, dev = self.batch_size[0], self.device
        mask = tensordict.get("_reset", None) if tensordict is not None else None
        ids = torch.arange(n, device=dev) if mask is None else mask.reshape(n).nonzero().squeeze(-1)
        draws = [self._draw_episode() for _ in range(len(ids))]
        map_ids = torch.tensor([d[0] for d in draws], dtype=torch.long, device=dev)
        starts = torch.tensor([d[1] for d in draws], dtype=torch.float32, device=dev).reshape(-1, 2)
        goals = torch.tensor([d[2] for d in draws], dtype=torch.float32, device=dev).reshape(-1, 2)
        yaws = torch.tensor([d[3] for d in draws], dtype=torch.float32, device=dev)
        poses = torch.cat([starts, self.maps.height(starts, map_ids)[:, None], yaws[:, None]], dim=-1)
        state = self._backend_reset(ids, poses, map_ids).to(dev)
        self._check_state(state, ids)
        self._map_ids[ids], self._goals[ids] = map_ids, goals
        self._goal_z[ids] = self.maps.height(goals, map_ids)
        self._state[ids] = state
        xy = state["position"][:, :2]
        heights, cells = self._look()
        self._ground = heights[:, 0]
        self._steps[ids] = 0
        self._speed[ids] = 0.0
        self._trail[ids] = xy[:, None].expand(-1, self._stuck_steps + 1, 2)
        self._headings[ids] = state["yaw"][:, None].expand(-1, self.settings.history)
        self._strides[ids] = 0.0
        zeros = torch.zeros(n, 1, device=dev)
        false = torch.zeros(n, 1, dtype=torch.bool, device=dev)
        out = self._observe(heights, cells)
        out.update(
            cost=zeros, unsafe=zeros.clone(), energy=zeros.clone(), paper_reward=zeros.clone(), success=false,
            failure_reason=torch.zeros(n, 1, dtype=torch.long, device=dev),
            done=false.clone(), terminated=false.clone(), truncated=false.clone(),
            **{k: zeros.clone() for k in self.backend_extra_keys},
        )
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=dev)  # like torchrl's own envs

    @property
    def map_ids(self) -> torch.Tensor:
        """The map (index into ``self.maps``) of each env's current episode, (N,) int64."""
        return self._map_ids.clone()

    @property
    def goals(self) -> torch.Tensor:
        """Each env's goal (x, y) in world metres, (N, 2)."""
        return self._goals.clone()

    def _check_state(self, state: TensorDictBase, env_ids: torch.Tensor | None = None) -> None:
        """Raise ValueError if the backend returned NaN or inf (e.g. a physics blow-up); ``env_ids``: its rows."""
        values = [value.reshape(value.shape[0], -1) for value in state.values()]
        if torch.isfinite(torch.cat(values, dim=-1)).all():
            return
        env_ids = torch.arange(state.shape[0], device=self.device) if env_ids is None else env_ids
        for key, value in zip(state.keys(), values):
            finite = torch.isfinite(value).all(-1)
            if not finite.all():
                raise ValueError(f"backend state {key!r} is NaN or inf at env index {env_ids[~finite].tolist()}")

    def _look(self, *points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Ground heights and cell indices (N, 1 + len(points) + P*P) under the robots, at each of ``points``
        (N, 2) and at the egocentric patch samples, in one map query each (small batches pay per query)."""
        st = self._state
        xy = st["position"][:, :2]
        pts = torch.cat([xy[:, None], *(p[:, None] for p in points), self.patch.points(xy, st["yaw"])], dim=1)
        ids = self._map_ids[:, None].expand(pts.shape[:-1])
        return self.maps.height(pts, ids), self.maps.index(pts, ids)

    def _observe(self, heights: torch.Tensor, cells: torch.Tensor) -> dict:
        """The observation keys, with the map lookups of :meth:`_look` at the current state."""
        st = self._state
        xy, yaw = st["position"][:, :2], st["yaw"]
        dx, dy = (self._goals - xy).unbind(-1)
        c, s = torch.cos(yaw), torch.sin(yaw)
        dz = self._goal_z - self._ground
        goal_vector = torch.stack([c * dx + s * dy, -s * dx + c * dy, dz], -1)
        patch = -self.patch.size**2
        return {
            "pose": torch.cat([st["position"], yaw[:, None]], dim=-1),
            "velocity": st["velocity"].clone(),
            "attitude": torch.stack([st["roll"], st["pitch"], st["up_z"]], dim=-1),
            "goal_vector": goal_vector,
            **self.patch.read(self.maps, heights[:, patch:] - heights[:, :1], cells[:, patch:]),
            "heading_history": self._headings.clone(),
            "stride_history": self._strides.clone(),
        }

    def _check_action(self, action: torch.Tensor) -> torch.Tensor:
        if not torch.isfinite(action).all():
            finite = torch.isfinite(action).all(-1)
            bad = (~finite).nonzero().squeeze(-1).tolist()
            raise ValueError(f"action contains NaN or inf at env index {bad}: {action[~finite].tolist()}")
        return action.clamp(*self._action_bounds)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        dt, dev = self.settings.control_dt, self.device
        commands = self._check_action(tensordict.get("action").to(dev, torch.float32))
        p0, yaw0, z0 = self._state["position"][:, :2], self._state["yaw"], self._ground
        state = self._backend_step(commands).to(dev)
        self._check_state(state)
        self._state = st = state
        ids, maps = self._map_ids, self.maps
        p1 = st["position"][:, :2]
        disp = p1 - p0
        dd = _length(disp)
        heading = torch.where(dd > 1e-6, torch.atan2(disp[:, 1], disp[:, 0]), st["yaw"])
        mid = (p0 + p1) / 2
        heights, cells = self._look(mid)
        self._ground = heights[:, 0]
        dz = self._ground - z0
        at_p1, at_mid = cells[:, 0], cells[:, 1]
        unsafe = is_unsafe(
            maps.cell("slope", index=at_p1), st["pitch"], st["roll"],
            restricted=maps.cell("obstacle_mask", index=at_p1) > 0, config=self.safety, validate=False,
        ).float()  # validate=False: the state is checked above, the map heights when the map was built
        t = Transition(
            dd=dd, dz=dz, crr=maps.cell("rolling_resistance", index=at_mid),
            v_soil=maps.cell("nominal_speed", index=at_mid), heading=heading,
            phi=maps.cell("grain", index=at_mid), dt=dt, unsafe=unsafe,
        )
        cost = self.costs.cost(self.kind, t, validate=False)
        paper_reward = self.costs.reward(self.kind, t, validate=False, cost=cost)
        speed = torch.sqrt(dd * dd + dz * dz) / dt  # along the ground: P_terrain's v is the speed on the slope
        energy = self.energy_model.step_energy(
            speed=speed, accel=(speed - self._speed) / dt, omega=_wrap(st["yaw"] - yaw0) / dt,
            pitch=torch.atan2(dz, dd), crr=maps.effective_crr(mid, heading, ids, at_mid),
            mu=maps.cell("friction", index=at_mid), dt=dt,
        )
        self._speed = speed
        self._steps.add_(1)
        self._trail = torch.cat([self._trail[:, 1:], p1[:, None]], dim=1)
        self._headings = torch.cat([st["yaw"][:, None], self._headings[:, :-1]], dim=1)
        self._strides = torch.cat([dd[:, None], self._strides[:, :-1]], dim=1)

        fail = failure_reason(
            st["pitch"], st["roll"], st["up_z"], progress=_length(p1 - self._trail[:, 0]),
            elapsed=self._steps.float() * dt, off_map=~self.maps.inside(p1, self.edge_margin), config=self.safety,
            validate=False,
        )
        failed = fail != int(Failure.NONE)
        distance = _length(self._goals - p1)
        success = (distance <= self.goal_radius) & ~failed
        terminated = success | failed
        truncated = (self._steps >= self.settings.max_steps) & ~terminated
        s = self.settings
        reward = (
            paper_reward + s.progress_weight * (_length(self._goals - p0) - distance)
            + s.goal_bonus * success.float() - s.failure_penalty * failed.float()
        )
        out = self._observe(heights, cells)
        out.update(
            reward=reward[:, None], cost=cost[:, None].float(), unsafe=unsafe[:, None], energy=energy[:, None].float(),
            paper_reward=paper_reward[:, None].float(), success=success[:, None], failure_reason=fail[:, None],
            terminated=terminated[:, None], truncated=truncated[:, None], done=(terminated | truncated)[:, None],
            **{k: st[k][:, None].clone() for k in self.backend_extra_keys},
        )
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=dev)  # like torchrl's own envs

    def close(self, *, raise_if_closed: bool = True):
        self._backend_close()
        return super().close(raise_if_closed=raise_if_closed)
