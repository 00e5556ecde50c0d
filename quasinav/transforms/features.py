"""The paper's terrain features f(s) = [z, grad z, n, t, r, mu, rho, kappa, d] as TorchRL transforms.

Each transform computes one feature from the env's raw sensing (see :mod:`quasinav.envs.base`), on the
env after steps *and* resets, and on any TensorDict through ``forward`` (replay-buffer samples; for
``("next", ...)`` entries apply it to ``sample["next"]``). Patch features use the central ``window x
window`` samples of the egocentric patch (robot-centred, ``patch[..., forward, left]``); gradients are in
the body frame (forward, left).

Example:
    >>> from torchrl.envs import TransformedEnv
    >>> from quasinav.envs import HuskyTerrainEnv
    >>> env = TransformedEnv(HuskyTerrainEnv("hill", max_steps=5), TerrainFeatures(patch_resolution=0.25))
    >>> env.reset()["terrain_features"].shape
    torch.Size([1, 18])
"""

from __future__ import annotations

import functools

import torch
from torchrl.data import Unbounded
from torchrl.envs import Transform

from quasinav.terrain import SOILS, soil_table

__all__ = [
    "FeatureTransform",
    "Elevation",
    "Gradient",
    "SurfaceNormal",
    "TerrainClass",
    "Roughness",
    "Friction",
    "ObstacleDensity",
    "PathCurvature",
    "GoalDirection",
    "ElevationPatch",
    "TerrainFeatures",
    "plane_fit",
]


def _central(patch: torch.Tensor, window: int | None) -> torch.Tensor:
    """The central ``window x window`` block of ``(..., P, P)``; ``None``: the whole patch."""
    p = patch.shape[-1]
    if window is None:
        return patch
    if not 1 <= window <= p or (p - window) % 2:
        raise ValueError(f"window={window} must fit a {p}x{p} patch symmetrically (same parity, <= {p})")
    lo = (p - window) // 2
    return patch[..., lo:lo + window, lo:lo + window]


def plane_fit(elevation_patch: torch.Tensor, spacing: float, window: int | None):
    """Least-squares plane over the central window: ``(gradient (..., 2), residual (..., w, w))``.

    Exact on planes; the gradient is (dz/d forward, dz/d left).
    """
    z = _central(elevation_patch, window)
    u, denom = _plane_axis(z.shape[-1], spacing, z.dtype, z.device)
    gx = (z * u[:, None]).sum((-2, -1)) / denom
    gy = (z * u[None, :]).sum((-2, -1)) / denom
    fit = z.mean((-2, -1), keepdim=True) + gx[..., None, None] * u[:, None] + gy[..., None, None] * u[None, :]
    return torch.stack([gx, gy], dim=-1), z - fit


@functools.lru_cache(maxsize=16)
def _plane_axis(w: int, spacing: float, dtype: torch.dtype, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """The window's sample offsets ``u`` (m) and the fit's denominator ``w * sum(u^2)``, built once per window:
    the env computes the features every step, for a few robots at a time, so the fixed ops add up."""
    u = (torch.arange(w, dtype=dtype, device=device) - (w - 1) / 2) * spacing
    return u, w * (u**2).sum()


@functools.lru_cache(maxsize=8)
def _soil_column(field: str, device: torch.device) -> torch.Tensor:
    """:func:`soil_table` as a tensor on ``device``, built once."""
    return torch.as_tensor(soil_table(field), device=device)


class FeatureTransform(Transform):
    """One feature ``out_key`` computed by :meth:`compute` from the raw entries ``in_keys``.

    Subclasses set ``default_in_keys``, ``default_out_key`` and ``size`` (or override :meth:`feature_shape`).
    """

    default_in_keys: tuple[str, ...] = ()
    default_out_key: str = ""
    size: int = 1

    def __init__(self, in_keys=None, out_key=None):
        super().__init__(in_keys=list(in_keys or self.default_in_keys), out_keys=[out_key or self.default_out_key])

    def compute(self, *inputs: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def feature_shape(self, in_shape: torch.Size) -> tuple[int, ...]:
        """Trailing shape of the feature, given the first input's trailing (non-batch) shape."""
        return (self.size,)

    def _call(self, tensordict):
        tensordict.set(self.out_keys[0], self.compute(*(tensordict.get(k) for k in self.in_keys)))
        return tensordict

    def forward(self, tensordict):
        return self._call(tensordict)

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        ref = observation_spec[self.in_keys[0]]
        shape = self.feature_shape(ref.shape[observation_spec.ndim:])
        observation_spec[self.out_keys[0]] = Unbounded(
            shape=(*observation_spec.shape, *shape), dtype=torch.float32, device=ref.device
        )
        return observation_spec


class _PatchFeature(FeatureTransform):
    """A feature of the central ``window x window`` samples of a patch (``None``: the whole patch)."""

    def __init__(self, window: int | None = 4, in_keys=None, out_key=None):
        super().__init__(in_keys, out_key)
        self.window = window


class Elevation(FeatureTransform):
    """z: the robot's elevation (m), from ``pose[..., 2]``."""

    default_in_keys, default_out_key = ("pose",), "elevation"

    def compute(self, pose):
        return pose[..., 2:3]


class _PlaneFeature(_PatchFeature):
    """A feature of the plane fitted to the elevation patch (:func:`plane_fit`); needs the patch spacing (m)."""

    default_in_keys = ("elevation_patch",)

    def __init__(self, patch_resolution: float, window: int | None = 4, in_keys=None, out_key=None):
        super().__init__(window, in_keys, out_key)
        if not patch_resolution > 0:
            raise ValueError(f"patch_resolution must be > 0, got {patch_resolution}")
        self.patch_resolution = patch_resolution

    def compute(self, patch):
        return self.from_fit(*plane_fit(patch, self.patch_resolution, self.window))

    def from_fit(self, gradient: torch.Tensor, residual: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError


class Gradient(_PlaneFeature):
    """grad z: the body-frame gradient (dz/d forward, dz/d left) of the plane fitted to the central window."""

    default_out_key, size = "gradient", 2

    def from_fit(self, gradient, residual):
        return gradient


class SurfaceNormal(_PlaneFeature):
    """n: the unit upward normal (body frame) of the fitted plane."""

    default_out_key, size = "normal", 3

    def from_fit(self, gradient, residual):
        n = torch.cat([-gradient, torch.ones_like(gradient[..., :1])], dim=-1)
        return n / n.norm(dim=-1, keepdim=True)


class Roughness(_PlaneFeature):
    """r: RMS (m) of the residual of the plane fit over the central window (0 on any plane)."""

    default_out_key = "roughness"

    def from_fit(self, gradient, residual):
        return residual.pow(2).mean((-2, -1)).sqrt()[..., None]


class TerrainClass(_PatchFeature):
    """t: the fraction of each soil class in the central window (one-hot on a uniform patch)."""

    default_in_keys, default_out_key, size = ("class_patch",), "terrain_class", len(SOILS)

    def compute(self, classes):
        window = _central(classes, self.window).long()
        return torch.nn.functional.one_hot(window, len(SOILS)).float().mean((-3, -2))


class Friction(_PatchFeature):
    """mu: the mean soil friction coefficient over the central window."""

    default_in_keys, default_out_key = ("class_patch",), "friction"

    def compute(self, classes):
        return _soil_column("mu", classes.device)[_central(classes, self.window).long()].mean((-2, -1))[..., None]


class ObstacleDensity(_PatchFeature):
    """rho: the fraction of obstacle samples in the window (default: the whole patch)."""

    default_in_keys, default_out_key = ("obstacle_patch",), "obstacle_density"

    def __init__(self, window: int | None = None, in_keys=None, out_key=None):
        super().__init__(window, in_keys, out_key)

    def compute(self, obstacles):
        return _central(obstacles, self.window).float().mean((-2, -1))[..., None]


class PathCurvature(FeatureTransform):
    """kappa (1/m): heading change over distance travelled in the recent history, clamped to ``max_curvature``.

    ``kappa = sum(wrap(psi_k - psi_{k+1})) / max(sum(strides), min_distance)``.
    """

    default_in_keys, default_out_key = ("heading_history", "stride_history"), "curvature"

    def __init__(self, min_distance: float = 0.05, max_curvature: float = 5.0, in_keys=None, out_key=None):
        super().__init__(in_keys, out_key)
        self.min_distance, self.max_curvature = min_distance, max_curvature

    def compute(self, headings, strides):
        turn = headings[..., :-1] - headings[..., 1:]
        turn = torch.atan2(torch.sin(turn), torch.cos(turn)).sum(-1)
        kappa = turn / strides.sum(-1).clamp_min(self.min_distance)
        return kappa.clamp(-self.max_curvature, self.max_curvature)[..., None]


class GoalDirection(FeatureTransform):
    """d: the body-frame unit direction to the goal and its horizontal distance (m): (cos, sin, distance)."""

    default_in_keys, default_out_key, size = ("goal_vector",), "goal_direction", 3

    def compute(self, goal_vector):
        planar = goal_vector[..., :2]
        distance = planar.norm(dim=-1, keepdim=True)
        return torch.cat([planar / distance.clamp_min(1e-6), distance], dim=-1)


class ElevationPatch(FeatureTransform):
    """The egocentric elevation patch as a one-channel image ``(..., 1, P, P)`` for a conv encoder."""

    default_in_keys, default_out_key = ("elevation_patch",), "elevation_map"

    def compute(self, patch):
        return patch.unsqueeze(-3)

    def feature_shape(self, in_shape):
        return (1, *in_shape)


class TerrainFeatures(FeatureTransform):
    """All of f(s) concatenated into ``out_key`` (18 values, in the paper's order), also writing each part's key.

    It composes the part transforms (their ``compute``) in one transform, so the plane fit is done once.

    Args:
        patch_resolution: metres between patch samples (``env.patch_resolution``).
        window: central window (samples) of the patch features.
        include_patch: also write the conv-encoder input ``elevation_map`` (:class:`ElevationPatch`).
    """

    def __init__(self, patch_resolution: float, window: int = 4, include_patch: bool = False,
                 out_key: str = "terrain_features"):
        plane = dict(patch_resolution=patch_resolution, window=window)
        parts = [
            Elevation(), Gradient(**plane), SurfaceNormal(**plane), TerrainClass(window), Roughness(**plane),
            Friction(window), ObstacleDensity(), PathCurvature(), GoalDirection(),
        ]
        extra = [ElevationPatch()] if include_patch else []
        in_keys = list(dict.fromkeys(k for t in parts + extra for k in t.in_keys))
        Transform.__init__(self, in_keys=in_keys, out_keys=[out_key] + [t.out_keys[0] for t in parts + extra])
        self.size = sum(t.size for t in parts)
        self.parts, self.extra = parts, extra  # plain lists: the parts are not sub-modules of a Compose
        self.patch_resolution, self.window = patch_resolution, window

    @classmethod
    def for_env(cls, env, **kwargs) -> TerrainFeatures:
        """Features matching ``env``'s patch spacing."""
        return cls(env.patch_resolution, **kwargs)

    def _call(self, tensordict):
        fit = plane_fit(tensordict.get("elevation_patch"), self.patch_resolution, self.window)
        values = []
        for t in self.parts + self.extra:
            if isinstance(t, _PlaneFeature):
                value = t.from_fit(*fit)
            else:
                value = t.compute(*(tensordict.get(k) for k in t.in_keys))
            tensordict.set(t.out_keys[0], value)
            values.append(value)
        tensordict.set(self.out_keys[0], torch.cat(values[: len(self.parts)], dim=-1))
        return tensordict

    def transform_observation_spec(self, observation_spec):
        for t in self.parts + self.extra:
            observation_spec = t.transform_observation_spec(observation_spec)
        return super().transform_observation_spec(observation_spec)
