"""The offline route-quality check: exploration data, segments, the segment loss, calibration, shifts, the script."""

import argparse
import importlib.util
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from quasinav.agent.networks import QuasimetricModel
from quasinav.agent.quasimetric_update import QuasimetricUpdate
from quasinav.objectives import SegmentCostLoss
from quasinav.objectives.quasimetric_cost import cost_loss_calibration
from quasinav.planning.route_field import RouteGuidance
from quasinav.quasimetrics import IQEHead, StateActionEmbedding
from quasinav.terrain import make_scenario
from quasinav.validation.route_quality import (VARIANTS, TrainedVariant, explore, route_quality, shifted,
                                               train_variant, training_batch)

ROOT = Path(__file__).resolve().parents[1]
SMALL = dict(size=48, start_goal_offset=3.0)


@pytest.fixture(scope="module")
def maps():
    return [make_scenario("directional", seed=k, **SMALL) for k in range(2)]


@pytest.fixture(scope="module")
def rollout(maps):
    return explore(maps, num_envs=6, steps=60, seed=3)


def test_segments_sum_the_step_energies_of_their_episode(rollout, maps):
    batch = training_batch(rollout, maps, "position", max_segment=5, seed=1).reshape(*rollout.batch_size)
    energy, done = rollout["next", "energy"][..., 0].numpy(), rollout["next", "done"][..., 0].numpy()
    position = rollout["next", "pose"][..., :3]
    assert done.any()  # episodes end (off the map) and restart inside the rollout
    steps = batch["future", "steps"]
    assert steps.min() >= 1 and steps.max() == 5 and (steps < 5).any()
    for n in range(rollout.batch_size[0]):
        for t in range(rollout.batch_size[1]):
            k = int(steps[n, t])
            assert not done[n, t:t + k - 1].any()  # never across an episode's end
            assert batch["future", "energy"][n, t, 0] == pytest.approx(energy[n, t:t + k].sum(), rel=1e-5)
            torch.testing.assert_close(batch["future", "qm_state"][n, t], position[n, t + k - 1] / 16.0)


def test_exploration_drives_every_heading(maps):
    rollout = explore(maps, num_envs=32, steps=80, seed=4)
    step = (rollout["next", "pose"] - rollout["pose"])[..., :2].reshape(-1, 2)
    moving = step.norm(dim=-1) > 0.05
    assert 0.5 < moving.float().mean() < 1.0  # mostly straight runs, some turns in place
    octant = ((torch.atan2(step[moving, 1], step[moving, 0]) + math.pi) / (math.pi / 4)).long().clamp(max=7)
    assert (torch.bincount(octant, minlength=8) > 0.03 * moving.sum()).all()
    speed = step[moving].norm(dim=-1) / 0.1
    assert 0.7 < float(speed.median()) < 0.85  # the oracle's nominal 0.8 m/s


def test_segment_loss_value_and_fit():
    embedding = StateActionEmbedding(3, 2, 16, hidden=(32,))
    loss = SegmentCostLoss(embedding, IQEHead(16, components=4), cost_floor=0.5)
    obs = torch.randn(6, 3)
    future = obs + torch.randn(6, 3)
    cost = torch.tensor([0.2, 1.0, 2.0, 3.0, 4.0, 5.0])
    data = TensorDict({"observation": obs, "future": {"observation": future, "cost": cost[:, None]}}, [6])
    with torch.no_grad():
        d = loss.head(embedding.embed_state(obs), embedding.embed_state(future))
    expected = ((d - cost) ** 2 / cost.clamp_min(0.5)).mean()
    assert loss(data)["loss_segment"].item() == pytest.approx(float(expected), rel=1e-6)
    optim = torch.optim.Adam(embedding.parameters(), lr=1e-2)
    for _ in range(300):
        optim.zero_grad()
        loss(data)["loss_segment"].backward()
        optim.step()
    assert loss(data)["loss_segment"].item() < 0.05 * float(expected)
    with pytest.raises(ValueError, match="future_cost must be non-negative"):
        loss(data.set(("future", "cost"), -cost[:, None]))


def test_calibration_is_in_units_of_the_median_step():
    cost = torch.tensor([0.0, 6.0, 8.0, 10.0])  # the first step did not move
    length = torch.tensor([0.0, 0.08, 0.08, 0.1])
    cal = cost_loss_calibration(cost, length, torch.full((10,), 20.0))
    assert cal["cost_scale"] == pytest.approx(1 / 8.0)
    assert cal["offset"] == pytest.approx(20.0 * 100.0 / 8.0)  # 20 m at 100 J/m (the median of 75, 100, 100)
    with pytest.raises(ValueError, match="no transition moved"):
        cost_loss_calibration(torch.zeros(3), torch.zeros(3), torch.ones(3))


def test_update_rejects_a_local_frame_with_random_pair_losses():
    model = QuasimetricModel("iqe", 16, 4, 32, frame="local")
    settings = dict(target="energy", cost_scale=1.0, lr=1e-3, lagrange_lr=1e-2, updates=1, batch_size=4,
                    buffer_size=8, offset=5.0, epsilon=0.1, margin=1.0)
    for loss in ("cost", "contrastive"):
        with pytest.raises(ValueError, match="loss='segment'"):
            QuasimetricUpdate(model, loss=loss, **settings)
    with pytest.raises(ValueError, match="'segment'"):
        QuasimetricUpdate(QuasimetricModel("iqe", 16, 4, 32), loss="regression", **settings)


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_every_variant_trains_and_prices_routes(variant, rollout, maps):
    trained = train_variant(variant, rollout, maps, updates=3, batch_size=16, dim=16, components=4, hidden=16)
    res = route_quality(trained, make_scenario("directional", seed=50, **SMALL), pairs=3, seed=50, min_distance=3.0)
    assert res["learned"].size == res["length"].size > 0
    assert (res["learned"] >= 1 - 1e-9).all() and (res["length"] >= 1 - 1e-9).all()  # nothing beats the optimum
    np.testing.assert_allclose(res["oracle"], 1.0, rtol=1e-9)
    assert -1 <= res["spearman"][0] <= 1
    assert np.isnan(res["direct"]).all() == (variant.loss == "contrastive")


def test_edge_energies_as_weights_route_optimally_and_lengths_do_not(monkeypatch):
    """If the learned weights were the exact edge energies, every learned route would be grid-optimal."""
    monkeypatch.setattr(RouteGuidance, "edge_weights", lambda self, k: self.graphs[k].energy)
    trained = TrainedVariant(VARIANTS[0], QuasimetricModel("iqe", 16, 4, 16), 1.0, {})
    res = route_quality(trained, make_scenario("directional", seed=60), pairs=4, seed=60)
    np.testing.assert_allclose(res["learned"], 1.0, rtol=1e-9)
    assert res["spearman"][0] == pytest.approx(1.0)
    assert np.median(res["length"]) > 1.2  # directional: the shortest route runs against the grain


def test_shifts_change_what_they_say_and_nothing_else():
    base = make_scenario("undulating", seed=3)
    moved = shifted("undulating", 3)
    np.testing.assert_array_equal(moved.terrain.heights, base.terrain.heights)
    assert not (moved.terrain.classes == base.terrain.classes).any()  # every patch relabelled
    d = shifted("directional", 3).grain - make_scenario("directional", seed=3).grain
    np.testing.assert_allclose(np.cos(d), 0.0, atol=1e-6)  # turned by 90 deg
    assert shifted("hill", 3).terrain.heights.max() > 1.6 * make_scenario("hill", seed=3).terrain.heights.max()
    with pytest.raises(ValueError, match="mars"):
        shifted("mars", 3)


def test_quick_script_writes_its_report(tmp_path):
    out = tmp_path / "routes.md"
    run = subprocess.run([sys.executable, "scripts/route_quality.py", "--quick", "--eval-seeds", "2000-2001",
                          "--shift-maps", "1", "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    text = out.read_text()
    assert "--quick" in text and "seeds 2000..2001" in text and "load average" in text
    for name in ("undulating", "hill", "directional"):
        assert f"## {name}" in text
    assert all(v.name in text for v in VARIANTS)
    last = text.strip().splitlines()[-1]
    assert re.fullmatch(r"learned_route_energy_ratio_max: \d+\.\d{3}", last)
    assert float(last.split(": ")[1]) >= 1.0


def test_held_out_seeds_are_parsed_and_training_seeds_refused():
    spec = importlib.util.spec_from_file_location("route_quality_script", ROOT / "scripts" / "route_quality.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.seed_range("2000-2019") == range(2000, 2020)
    for bad, match in (("3-9", "training"), ("2000", "A-B"), ("2010-2000", "A <= B")):
        with pytest.raises(argparse.ArgumentTypeError, match=match):
            script.seed_range(bad)
