"""Top-down trajectory PNGs."""

import numpy as np
from PIL import Image

from quasinav.envs import plane_scenario, save_trajectory_png, trajectory_image
from quasinav.terrain import make_scenario


def test_png_of_a_rollout_trajectory(tmp_path):
    sc = make_scenario("undulating", seed=0, size=32)
    xy = np.stack([np.linspace(-3, 3, 20), np.sin(np.linspace(0, 3, 20))], -1)
    path = save_trajectory_png(tmp_path / "sub" / "traj.png", sc, xy, title="test")
    img = np.asarray(Image.open(path))
    assert img.shape[0] == img.shape[1] == 600 and img.shape[2] in (3, 4)


def test_trajectory_is_drawn():
    sc = plane_scenario(size=32)
    empty = trajectory_image(sc.terrain, np.zeros((0, 2)))
    drawn = trajectory_image(sc.terrain, np.array([[-3.0, -3.0], [3.0, 3.0]]))
    assert empty.shape == drawn.shape and empty.dtype == np.uint8
    assert (np.abs(empty.astype(int) - drawn.astype(int)).sum(-1) > 0).sum() > 100
