"""TorchRL transforms of QuasiNav: the paper's terrain features f(s)."""

from quasinav.transforms.features import (
    Elevation,
    ElevationPatch,
    FeatureTransform,
    Friction,
    GoalDirection,
    Gradient,
    ObstacleDensity,
    PathCurvature,
    Roughness,
    SurfaceNormal,
    TerrainClass,
    TerrainFeatures,
    plane_fit,
)

__all__ = [
    "Elevation",
    "ElevationPatch",
    "FeatureTransform",
    "Friction",
    "GoalDirection",
    "Gradient",
    "ObstacleDensity",
    "PathCurvature",
    "Roughness",
    "SurfaceNormal",
    "TerrainClass",
    "TerrainFeatures",
    "plane_fit",
]
