"""TerrainMap: the exact height rule, derived fields on analytic surfaces, validation."""

import numpy as np
import pytest
import torch

from quasinav.terrain import SOILS, TerrainMap, height_at_torch, soil_index, soil_table


def _plane(a=0.3, b=-0.2, c=1.0, n=(9, 7), res=0.5, classes=None):
    t = TerrainMap(np.zeros(n), np.zeros(n), res)
    x, y = t.xy_of(np.arange(n[0])[:, None], np.arange(n[1])[None, :])
    h = a * x + b * y + c
    return TerrainMap(h, np.zeros(n) if classes is None else classes, res), (a, b, c)


def _brute_force_height(h, res, origin, x, y):
    """Point-in-triangle search over every triangle of the mesh, then barycentric interpolation."""
    nx, ny = h.shape
    for i in range(nx - 1):
        for j in range(ny - 1):
            p = lambda di, dj: np.array([origin[0] + (i + di) * res, origin[1] + (j + dj) * res, h[i + di, j + dj]])
            for tri in ((p(0, 0), p(1, 0), p(0, 1)), (p(1, 1), p(0, 1), p(1, 0))):
                a, b, c = tri
                m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
                l1, l2 = np.linalg.solve(m, [x - a[0], y - a[1]])
                if l1 >= -1e-9 and l2 >= -1e-9 and l1 + l2 <= 1 + 1e-9:
                    return a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2])
    raise AssertionError("point outside mesh")


def test_height_rule_exact_on_plane():
    t, (a, b, c) = _plane()
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = t.extent
    x, y = rng.uniform(x0, x1, 500), rng.uniform(y0, y1, 500)
    np.testing.assert_allclose(t.height_at(x, y), a * x + b * y + c, atol=1e-5)


def test_height_rule_matches_brute_force_triangles_on_noise():
    rng = np.random.default_rng(1)
    h = rng.normal(size=(6, 5)).astype(np.float32)
    t = TerrainMap(h, np.zeros(h.shape), 0.4)
    x0, x1, y0, y1 = t.extent
    for x, y in zip(rng.uniform(x0, x1, 60), rng.uniform(y0, y1, 60)):
        assert t.height_at(x, y) == pytest.approx(_brute_force_height(t.heights, 0.4, t.origin, x, y), abs=1e-5)
    # the other diagonal / bilinear would differ: the rule is not trivially satisfied
    i, j = 2, 2
    fx, fy = 0.7, 0.6
    x, y = t.origin[0] + (i + fx) * 0.4, t.origin[1] + (j + fy) * 0.4
    bilinear = (
        h[i, j] * (1 - fx) * (1 - fy) + h[i + 1, j] * fx * (1 - fy) + h[i, j + 1] * (1 - fx) * fy + h[i + 1, j + 1] * fx * fy
    )
    assert abs(t.height_at(x, y) - bilinear) > 1e-3


def test_torch_height_matches_numpy_and_batches_over_maps():
    rng = np.random.default_rng(2)
    maps = [TerrainMap(rng.normal(size=(8, 8)), np.zeros((8, 8)), 0.25) for _ in range(3)]
    stack = torch.tensor(np.stack([m.heights for m in maps]))
    x0, x1, y0, y1 = maps[0].extent
    x, y = rng.uniform(x0, x1, 200), rng.uniform(y0, y1, 200)
    idx = rng.integers(0, 3, 200)
    got = height_at_torch(stack, torch.tensor(x), torch.tensor(y), 0.25, maps[0].origin, torch.tensor(idx))
    want = np.array([maps[k].height_at(a, b) for k, a, b in zip(idx, x, y)])
    np.testing.assert_allclose(got.numpy(), want, atol=1e-5)


def test_default_origin_centres_map_like_pybullet():
    t = TerrainMap(np.zeros((128, 96)), np.zeros((128, 96)), 0.25)
    assert t.extent == pytest.approx((-15.875, 15.875, -11.875, 11.875))


def test_plane_fields_constant_and_exact():
    t, (a, b, _) = _plane()
    np.testing.assert_allclose(t.gradient[..., 0], a, atol=1e-5)
    np.testing.assert_allclose(t.gradient[..., 1], b, atol=1e-5)
    n = np.array([-a, -b, 1.0]) / np.linalg.norm([-a, -b, 1.0])
    np.testing.assert_allclose(t.normal, np.broadcast_to(n, t.normal.shape), atol=1e-5)
    np.testing.assert_allclose(t.slope, np.arctan(np.hypot(a, b)), atol=1e-5)
    np.testing.assert_allclose(t.roughness, 0.0, atol=1e-4)


def test_roughness_detects_bumps():
    rng = np.random.default_rng(3)
    smooth, _ = _plane(n=(20, 20))
    bumpy = TerrainMap(smooth.heights + 0.05 * rng.normal(size=(20, 20)), np.zeros((20, 20)), 0.5)
    assert bumpy.roughness.mean() > 10 * smooth.roughness.mean() + 0.01


def test_soil_fields_follow_classes():
    classes = np.zeros((6, 6), dtype=np.uint8)
    classes[3:, :] = soil_index("mud")
    t = TerrainMap(np.zeros((6, 6)), classes, 0.5)
    assert (t.friction[3:] == SOILS[soil_index("mud")].mu).all()
    assert (t.rolling_resistance[:3] == SOILS[0].crr).all()
    np.testing.assert_array_equal(t.nominal_speed, soil_table("nominal_speed")[classes])


def test_obstacle_mask_and_density():
    t = TerrainMap(np.zeros((21, 21)), np.zeros((21, 21)), 0.25, obstacles=[[0.0, 0.0, 0.5]])
    assert t.obstacle_mask[10, 10] and not t.obstacle_mask[0, 0]
    assert t.obstacle_mask.sum() == sum(1 for i in range(-2, 3) for j in range(-2, 3) if i * i + j * j <= 4)
    assert t.obstacle_density[10, 10] > t.obstacle_density[0, 0] == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(heights=np.full((3, 3), np.nan), classes=np.zeros((3, 3)), resolution=0.5), "NaN"),
        (dict(heights=np.zeros((3, 3)), classes=np.zeros((3, 4)), resolution=0.5), "classes shape"),
        (dict(heights=np.zeros((3, 3)), classes=np.full((3, 3), 9), resolution=0.5), "classes must lie"),
        (dict(heights=np.zeros((3, 3)), classes=np.zeros((3, 3)), resolution=-1.0), "resolution"),
        (dict(heights=np.zeros(3), classes=np.zeros(3), resolution=0.5), "2-D"),
    ],
)
def test_bad_maps_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TerrainMap(**kwargs)


def test_unknown_soil_raises():
    with pytest.raises(ValueError, match="unknown soil 'lava'"):
        soil_index("lava")
