"""Top-down scenario figures (one module for every map figure)."""

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from quasinav.evaluation.figures import draw_scenario, figure_image, save_scenario_figure, scenario_figure
from quasinav.terrain import SOIL_NAMES, make_scenario, plane_scenario


def test_png_of_a_rollout_trajectory(tmp_path):
    sc = make_scenario("undulating", seed=0, size=32)
    xy = np.stack([np.linspace(-3, 3, 20), np.sin(np.linspace(0, 3, 20))], -1)
    path = save_scenario_figure(sc, tmp_path / "sub" / "traj.png", {"trajectory": xy}, title="test")
    img = np.asarray(Image.open(path))
    assert img.shape[0] == img.shape[1] == 704 and img.shape[2] in (3, 4)


def test_trajectory_is_drawn():
    sc = plane_scenario(size=32)
    empty = figure_image(scenario_figure(sc, {"trajectory": np.zeros((0, 2))}))
    drawn = figure_image(scenario_figure(sc, {"trajectory": np.array([[-3.0, -3.0], [3.0, 3.0]])}))
    assert empty.shape == drawn.shape and empty.dtype == np.uint8
    assert (np.abs(empty.astype(int) - drawn.astype(int)).sum(-1) > 0).sum() > 100


def test_map_legend_names_every_layer_present():
    directional = make_scenario("directional", seed=0, size=48)
    labels = [h.get_label() for h in draw_scenario(Figure().add_subplot(), directional)]
    assert "grain (cheap direction)" in labels and any(lab.startswith("unsafe") for lab in labels)
    present = {int(k) for k in np.unique(directional.terrain.classes)}
    assert {SOIL_NAMES[k] for k in present} <= set(labels)
    plane = draw_scenario(Figure().add_subplot(), plane_scenario(size=16))
    assert "grain (cheap direction)" not in [h.get_label() for h in plane]
