"""The quasimetric's state ``qm_state``: where a point is and, with ``inputs="terrain"``, what the ground there is.

* ``"position"`` -- ``(x, y, z) / scale``: blind to soil, roughness and grain (the learned d(s, g) can only
  answer with what it saw at those coordinates on the training maps);
* ``"terrain"`` -- ``(x, y, z) / scale`` followed by :data:`TERRAIN_CHANNELS` read from the map at (x, y)
  (nearest sample, like :meth:`~quasinav.terrain.TerrainMap.sample`), so ``d(s, s')`` can price the ground
  under a move on maps it was never trained on. Its heading dependence comes from the ordered pair
  (s -> s') and an asymmetric head (IQE), not from the state.

``qm_state`` is always in world coordinates. A quasimetric may compare two states in the ``"world"`` frame (as
they are) or in a ``"local"`` frame (:func:`local_frame`: both positions relative to the first state's, so a
pair's distance depends on where its second state lies *from* the first and on the terrain at both, never on
where on the map the pair is). In the world frame one embedding must hold every map position at once, so its
local cost per metre cannot change with the terrain without jumps where the terrain changes; the local frame has
no such jumps, but distances of pairs in different frames are not comparable (no random-pair push).

The channels, each scaled to order one: ``crr`` (rolling resistance / Crr of grass), ``mu`` (friction),
``roughness`` (in :data:`ROUGHNESS_UNIT` metres), ``slope`` (rad), ``gradient_x``, ``gradient_y`` (world-frame
dz/dx, dz/dy), ``normal_x``, ``normal_y``, ``normal_z`` (world-frame unit normal), ``grain_cos``, ``grain_sin``
(the direction of easy travel; zeros on maps without grain).

Who knows what (the privilege of each input): at the robot's own cell the soil-derived channels (crr, mu) and
the shape channels (roughness, slope, gradient, normal) are what its egocentric patch senses (``class_patch``
and ``elevation_patch``, :mod:`quasinav.envs.sensing`); the grain is not in the patch, so even at its own cell
it comes from the map. Everything at the goal (``qm_goal``) and at the route graph's nodes
(:mod:`quasinav.planning.route_field`) comes from the map: a privilege, like the map the route is planned on.
One function (:class:`QuasimetricState`) computes the state from the map for all three uses, so the states the
quasimetric is trained on and the states it is queried at are the same function of (map, x, y).

Example:
    >>> from quasinav.terrain import make_scenario
    >>> sc = make_scenario("directional", seed=0, size=32)
    >>> state = QuasimetricState([sc], "terrain", scale=1.0)
    >>> state(torch.tensor([[1.0, 2.0, 0.5]]), torch.tensor([0])).shape
    torch.Size([1, 14])
    >>> QuasimetricState([], "position", scale=2.0)(torch.tensor([[1.0, 2.0, 0.5]]))
    tensor([[0.5000, 1.0000, 0.2500]])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from quasinav.costs.scenario_costs import CRR_REF
from quasinav.terrain import Scenario

__all__ = ["QuasimetricState", "QM_INPUTS", "QM_FRAMES", "QM_SCALE", "LOCAL_SCALE", "TERRAIN_CHANNELS",
           "ROUGHNESS_UNIT", "terrain_channels", "qm_state_size", "local_frame"]

QM_INPUTS = ("position", "terrain")
QM_FRAMES = ("world", "local")
QM_SCALE = 16.0  # metres per position unit of qm_state
LOCAL_SCALE = 2.0  # metres per position unit in the local frame (chosen on validation maps 500-509, not 1 m)
ROUGHNESS_UNIT = 0.05  # metres per roughness unit of qm_state
TERRAIN_CHANNELS = ("crr", "mu", "roughness", "slope", "gradient_x", "gradient_y", "normal_x", "normal_y", "normal_z",
                    "grain_cos", "grain_sin")


def _check_inputs(inputs: str) -> None:
    if inputs not in QM_INPUTS:
        raise ValueError(f"quasimetric inputs must be one of {QM_INPUTS}, got {inputs!r}")


def qm_state_size(inputs: str) -> int:
    """Length of ``qm_state`` for ``inputs``.

    >>> qm_state_size("position"), qm_state_size("terrain")
    (3, 14)
    """
    _check_inputs(inputs)
    return 3 + (len(TERRAIN_CHANNELS) if inputs == "terrain" else 0)


def local_frame(states: torch.Tensor, origin: torch.Tensor, scale: float = QM_SCALE) -> torch.Tensor:
    """``states`` (``qm_state`` rows of position unit ``scale`` metres) with their positions taken relative to
    the positions of ``origin`` and expressed in units of :data:`LOCAL_SCALE` metres (the size of a route edge
    or a short driven segment, so a pair's offset is of order one).

    >>> local_frame(torch.tensor([[3.0, 4.0, 1.0, 0.5]]), torch.tensor([[1.0, 1.0, 1.0, 0.9]]), scale=2.0)
    tensor([[2.0000, 3.0000, 0.0000, 0.5000]])
    """
    return torch.cat([(states[..., :3] - origin[..., :3]) * (scale / LOCAL_SCALE), states[..., 3:]], dim=-1)


def terrain_channels(scenario: Scenario) -> np.ndarray:
    """``(Nx, Ny, C)`` float32: the :data:`TERRAIN_CHANNELS` of every map sample of ``scenario``."""
    t = scenario.terrain
    grain = np.zeros((*t.shape, 2)) if scenario.grain is None else np.stack([np.cos(scenario.grain),
                                                                              np.sin(scenario.grain)], -1)
    return np.concatenate([
        np.stack([t.rolling_resistance / CRR_REF, t.friction, t.roughness / ROUGHNESS_UNIT, t.slope], -1),
        t.gradient, t.normal, grain,
    ], axis=-1).astype(np.float32)


class QuasimetricState:
    """``qm_state`` of world points on maps ``scenarios`` (same shape, resolution and origin).

    Args:
        scenarios: the maps, indexed by ``map_ids`` (unused, and may be empty, with ``inputs="position"``).
        inputs: ``"position"`` or ``"terrain"`` (see the module docstring).
        scale: metres per position unit.

    Call it with ``position (..., 3)`` world (x, y, z) in metres and, for ``"terrain"``, ``map_ids`` of the
    same leading shape; it returns ``(..., size)`` float32.
    """

    def __init__(self, scenarios: Sequence[Scenario], inputs: str = "position", scale: float = QM_SCALE):
        _check_inputs(inputs)
        if not scale > 0:
            raise ValueError(f"scale must be > 0, got {scale}")
        self.inputs, self.scale, self.size = inputs, float(scale), qm_state_size(inputs)
        self.table = None
        if inputs == "terrain":
            if not scenarios:
                raise ValueError("inputs='terrain' reads the terrain from the maps: pass the scenarios")
            first = scenarios[0].terrain
            for sc in scenarios:
                if (sc.terrain.shape, sc.terrain.resolution, sc.terrain.origin) != (first.shape, first.resolution,
                                                                                     first.origin):
                    raise ValueError(f"all maps must share shape, resolution and origin; seed {sc.seed} differs")
            self.shape, self.resolution, self.origin = first.shape, first.resolution, first.origin
            self.table = torch.as_tensor(np.stack([terrain_channels(sc) for sc in scenarios]))  # (K, Nx, Ny, C)

    def __call__(self, position: torch.Tensor, map_ids: torch.Tensor | None = None) -> torch.Tensor:
        scaled = (position / self.scale).float()  # divided in the input's precision
        if self.table is None:
            return scaled
        if map_ids is None:
            raise ValueError("inputs='terrain' needs the map_ids of the points")
        nx, ny = self.shape
        i = torch.round((position[..., 0] - self.origin[0]) / self.resolution).long().clamp(0, nx - 1)
        j = torch.round((position[..., 1] - self.origin[1]) / self.resolution).long().clamp(0, ny - 1)
        k = map_ids.long().to(position.device).expand(i.shape)
        table = self.table.to(position.device)
        return torch.cat([scaled, table[k, i, j]], dim=-1)
