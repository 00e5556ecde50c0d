"""`HuskyWorld`: one PyBullet DIRECT client holding the terrain heightfield, the Husky and the obstacles.

Physics (checked in PyBullet 3.2.7 with pybullet_data's ``husky/husky.urdf``): the URDF's inertia-less dummy links get a negligible mass and inertia
(their 1 kg each moves to ``base_link``); wheels run in velocity control under a torque cap; (v, omega)
maps to skid-steer wheel speeds with the Clearpath track multiplier plus a yaw-rate PI loop at the physics
rate; per-soil friction and rolling resistance are written to each wheel every control step (Bullet
multiplies wheel and ground friction, and the ground is 1). Maps are swapped with
``replaceHeightfieldIndex``; the shape is first built over the stack's global height range so that
PyBullet's fixed z-centring and AABB fit every map.

Example:
    >>> from quasinav.envs.map_stack import MapStack
    >>> from quasinav.terrain import make_scenario
    >>> world = HuskyWorld(MapStack([make_scenario("hill", seed=0, size=32)]), PhysicsSettings(), 0.1)
    >>> z = float(world.maps.scenarios[0].terrain.height_at(0, 0))
    >>> row = world.reset((0.0, 0.0, z, 0.0), map_id=0, mu=[0.45] * 4, crr=[0.07] * 4)
    >>> len(row) == len(STATE_COLUMNS)
    True
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
from dataclasses import dataclass
from xml.etree import ElementTree

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils import bullet_client
from scipy.spatial.transform import Rotation

from quasinav.costs import EnergyConfig, RobotConstants
from quasinav.envs.map_stack import MapStack

__all__ = ["HuskyWorld", "PhysicsSettings", "STATE_COLUMNS", "wheel_offsets"]

# what `reset` and `step` return, in order
STATE_COLUMNS = ("x", "y", "z", "yaw", "pitch", "roll", "up_z", "v_forward", "v_lateral", "yaw_rate", "wheel_energy")
_WHEELS = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")
_URDF = "husky/husky.urdf"
_OBSTACLE_SINK = 0.3  # m of each obstacle cylinder below the ground, so a slope leaves no gap under it
_DUMMY_MASS = 1e-3  # kg given to the URDF's links that have no <inertial> (Bullet's default is 1 kg each)


@dataclass(frozen=True)
class PhysicsSettings:
    """PyBullet settings of :class:`HuskyWorld` (defaults: 120 Hz physics under 10 Hz control, the rates
    ``results/twin_calibration.md`` was measured at)."""

    physics_hz: float = 120.0
    solver_iterations: int = 50
    wheel_torque: float = 40.0  # N m cap per wheel
    wheel_speed_max: float = 10.0  # rad/s
    track_multiplier: float = 1.875  # Clearpath wheel_separation_multiplier
    yaw_kp: float = 1.0
    yaw_ki: float = 3.0
    settle_time: float = 0.1  # s at rest after a reset
    spawn_clearance: float = 0.02  # m above the ground
    obstacle_height: float = 1.0  # m above the ground

    def __post_init__(self):
        for name in ("physics_hz", "solver_iterations", "wheel_torque", "wheel_speed_max", "track_multiplier",
                     "obstacle_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"physics setting {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("yaw_kp", "yaw_ki", "settle_time", "spawn_clearance"):
            if getattr(self, name) < 0:
                raise ValueError(f"physics setting {name} must be >= 0, got {getattr(self, name)!r}")


@functools.cache
def _links_without_inertial() -> tuple[str, ...]:
    """Names of the Husky URDF's links with no ``<inertial>`` block (PyBullet gives those a tiny default inertia)."""
    root = ElementTree.parse(os.path.join(pybullet_data.getDataPath(), _URDF)).getroot()
    return tuple(link.get("name") for link in root.iter("link") if link.find("inertial") is None)


def wheel_offsets(robot: RobotConstants) -> np.ndarray:
    """Body-frame (forward, left) offsets (4, 2) of the wheel contact points, in the order of ``set_soil``."""
    a, b = robot.wheelbase / 2, robot.track / 2
    return np.array([[a, b], [a, -b], [-a, b], [-a, -b]], np.float32)


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level stdout (PyBullet's URDF warnings bypass Python's sys.stdout)."""
    sys.stdout.flush()
    fd = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(fd, 1)
            os.close(fd)


def _terrain_orientation(gradient: np.ndarray, yaw: float) -> list[float]:
    """Quaternion (x, y, z, w) with heading ``yaw`` and the body's up axis along the terrain normal."""
    up = np.array([-gradient[0], -gradient[1], 1.0])
    up /= np.linalg.norm(up)
    c, s = math.cos(yaw), math.sin(yaw)
    fwd = np.array([c, s, -(up[0] * c + up[1] * s) / up[2]])  # in the tangent plane, heading yaw
    fwd /= np.linalg.norm(fwd)
    return Rotation.from_matrix(np.stack([fwd, np.cross(up, fwd), up], axis=1)).as_quat().tolist()


class HuskyWorld:
    """One PyBullet client: heightfield of the current map, the Husky and the current map's obstacles."""

    def __init__(self, maps: MapStack, physics: PhysicsSettings, control_dt: float,
                 robot: RobotConstants | None = None):
        self.maps, self.physics = maps, physics
        self.robot_constants = robot or RobotConstants()
        self.dt = 1.0 / physics.physics_hz
        self.substeps = round(control_dt * physics.physics_hz)
        if self.substeps < 1 or abs(self.substeps * self.dt - control_dt) > 1e-9:
            raise ValueError(
                f"control_dt={control_dt} must be a whole number of physics steps at {physics.physics_hz} Hz")
        with _quiet_stdout():  # PyBullet prints "argv[0]=" on connect
            c = self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        c.setGravity(0, 0, -EnergyConfig().g)
        c.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=physics.solver_iterations)
        self._build_terrain()
        self._build_robot()
        self._obstacles = {k: self._make_obstacles(k) for k in range(len(maps))}
        self.map_id = -1
        # a clean state (robot parked in the air, at rest, solver caches initialised by one step): every
        # reset restores it first, so the same seed gives the same trajectory in any episode
        c.resetBasePositionAndOrientation(self.body, [0, 0, 1000.0], [0, 0, 0, 1])
        self._drive(0.0, 0.0)
        c.stepSimulation()
        self._park()
        self._clean_state = c.saveState()

    # ------------------------------------------------------------------ construction
    def _build_terrain(self) -> None:
        c, maps = self.client, self.maps
        nx, ny = maps.shape
        heights = maps.heights.cpu().numpy()
        lo, hi = float(heights.min()), float(heights.max())
        span = np.zeros((nx, ny), np.float32)
        span[0, 0], span[-1, -1] = lo, hi  # global range: fixes PyBullet's z-centring for every map
        self._shape_args = dict(shapeType=pybullet.GEOM_HEIGHTFIELD, meshScale=[maps.resolution, maps.resolution, 1.0],
                                numHeightfieldRows=nx, numHeightfieldColumns=ny)
        self._terrain_shape = c.createCollisionShape(heightfieldData=span.T.reshape(-1), **self._shape_args)
        x_min, x_max, y_min, y_max = maps.extent
        self.terrain = c.createMultiBody(0, self._terrain_shape,
                                         basePosition=[(x_min + x_max) / 2, (y_min + y_max) / 2, (lo + hi) / 2])
        c.changeDynamics(self.terrain, -1, lateralFriction=1.0, rollingFriction=0.0)

    def _build_robot(self) -> None:
        c = self.client
        with _quiet_stdout():
            self.body = c.loadURDF(_URDF, [0, 0, 0])
        joints = [c.getJointInfo(self.body, j) for j in range(c.getNumJoints(self.body))]
        self.wheels = [[info[1].decode() for info in joints].index(w) for w in _WHEELS]
        links = {info[12].decode(): j for j, info in enumerate(joints)}
        links[c.getBodyInfo(self.body)[0].decode()] = -1  # the root link
        moved = 0.0
        for name in _links_without_inertial():
            moved += c.getDynamicsInfo(self.body, links[name])[0] - _DUMMY_MASS
            c.changeDynamics(self.body, links[name], mass=_DUMMY_MASS, localInertiaDiagonal=[_DUMMY_MASS * 1e-3] * 3)
        chassis = links["base_link"]
        c.changeDynamics(self.body, chassis, mass=c.getDynamicsInfo(self.body, chassis)[0] + moved)

    def _set_map(self, map_id: int) -> None:
        """Swap the heightfield to ``map_id`` if needed and put its obstacles in place (others stay parked)."""
        c = self.client
        if map_id != self.map_id:
            heights = self.maps.heights[map_id].cpu().numpy()
            c.createCollisionShape(heightfieldData=heights.T.reshape(-1), replaceHeightfieldIndex=self._terrain_shape,
                                   **self._shape_args)
        for body, pos in zip(self._obstacles[map_id], self._obstacle_positions(map_id)):
            c.resetBasePositionAndOrientation(body, pos, [0, 0, 0, 1])
        self.map_id = map_id

    def _obstacle_positions(self, map_id: int) -> list[list[float]]:
        terrain = self.maps.scenarios[map_id].terrain
        centre = (self.physics.obstacle_height - _OBSTACLE_SINK) / 2
        return [[float(x), float(y), float(terrain.height_at(x, y)) + centre] for x, y, _ in terrain.obstacles]

    def _make_obstacles(self, map_id: int) -> list[int]:
        c, height = self.client, self.physics.obstacle_height + _OBSTACLE_SINK
        bodies = []
        for _, _, radius in self.maps.scenarios[map_id].terrain.obstacles:
            shape = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=float(radius), height=height)
            bodies.append(c.createMultiBody(0, shape, basePosition=[0, 0, -1000.0]))
        return bodies

    # ------------------------------------------------------------------ episodes
    def reset(self, pose, map_id: int, mu, crr) -> list[float]:
        """Place the robot at rest at ``pose`` = (x, y, ground z, yaw) on map ``map_id`` with wheel soil ``mu``,
        ``crr`` (see :meth:`set_soil`), let it settle; returns its state row."""
        c = self.client
        c.restoreState(self._clean_state)
        self._set_map(int(map_id))
        x, y, z, yaw = (float(v) for v in pose)
        gradient = self.maps.scenarios[self.map_id].terrain.sample(self.maps.scenarios[self.map_id].terrain.gradient,
                                                                   x, y)
        c.resetBasePositionAndOrientation(self.body, [x, y, z + self.physics.spawn_clearance],
                                          _terrain_orientation(gradient, yaw))
        self._park()
        self.set_soil(mu, crr)
        for _ in range(round(self.physics.settle_time / self.dt)):
            self._drive(0.0, 0.0)
            c.stepSimulation()
        return self._state_row(0.0)

    def _park(self) -> None:
        """Zero the robot's base and wheel velocities and the yaw loop."""
        self.client.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for j in self.wheels:
            self.client.resetJointState(self.body, j, 0.0, 0.0)
        self._integral = 0.0
        self._soil = None

    def _drive(self, left: float, right: float) -> None:
        """Velocity targets (rad/s) for the left and right wheels, under the torque cap."""
        self.client.setJointMotorControlArray(self.body, self.wheels, pybullet.VELOCITY_CONTROL,
                                              targetVelocities=[left, right, left, right],
                                              forces=[self.physics.wheel_torque] * 4)

    def set_soil(self, mu, crr) -> None:
        """Write per-wheel friction ``mu (4,)`` and rolling-resistance coefficients ``crr (4,)`` (order: _WHEELS)."""
        soil = (tuple(map(float, mu)), tuple(map(float, crr)))
        if soil == self._soil:
            return
        r = self.robot_constants.wheel_radius
        for j, m, cr in zip(self.wheels, *soil):
            self.client.changeDynamics(self.body, j, lateralFriction=m, rollingFriction=cr * r)
        self._soil = soil

    def step(self, v: float, omega: float) -> list[float]:
        """One control step under (v, omega): ``substeps`` physics steps with the yaw-rate loop; the state row."""
        c, p, rc = self.client, self.physics, self.robot_constants
        half_track = p.track_multiplier * rc.track / 2
        energy = 0.0
        for _ in range(self.substeps):
            _, orn = c.getBasePositionAndOrientation(self.body)
            _, ang = c.getBaseVelocity(self.body)
            up = c.getMatrixFromQuaternion(orn)[2::3]
            error = omega - (ang[0] * up[0] + ang[1] * up[1] + ang[2] * up[2])
            self._integral = min(max(self._integral + error * self.dt, -rc.omega_max), rc.omega_max)
            w = omega + p.yaw_kp * error + p.yaw_ki * self._integral
            left = min(max((v - w * half_track) / rc.wheel_radius, -p.wheel_speed_max), p.wheel_speed_max)
            right = min(max((v + w * half_track) / rc.wheel_radius, -p.wheel_speed_max), p.wheel_speed_max)
            self._drive(left, right)
            c.stepSimulation()
            for _, speed, _, torque in c.getJointStates(self.body, self.wheels):
                energy += max(speed * torque, 0.0) * self.dt
        return self._state_row(energy)

    def _state_row(self, wheel_energy: float) -> list[float]:
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.body)
        lin, ang = c.getBaseVelocity(self.body)
        m = c.getMatrixFromQuaternion(orn)  # row-major; columns are the body's forward, left, up axes
        fwd, left, up = m[0::3], m[1::3], m[2::3]
        dot = lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]  # noqa: E731
        return [
            pos[0], pos[1], pos[2], math.atan2(fwd[1], fwd[0]),
            math.asin(max(-1.0, min(1.0, fwd[2]))), math.asin(max(-1.0, min(1.0, left[2]))), up[2],
            dot(lin, fwd), dot(lin, left), dot(ang, up), wheel_energy,
        ]

    def camera_image(self, width: int = 320, height: int = 240, distance: float = 4.0) -> np.ndarray:
        """An RGB chase-camera image ``(height, width, 3)`` uint8 (TinyRenderer, works in DIRECT mode)."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.body)
        yaw = math.degrees(pybullet.getEulerFromQuaternion(orn)[2])
        view = c.computeViewMatrixFromYawPitchRoll(pos, distance, yaw - 90, -25, 0, 2)
        proj = c.computeProjectionMatrixFOV(60, width / height, 0.05, 100)
        img = c.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)[2]
        return np.asarray(img, np.uint8).reshape(height, width, 4)[..., :3]

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.disconnect()
