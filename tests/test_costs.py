"""Energy model, scenario costs and safety rules."""

import math

import numpy as np
import pytest
import torch

from quasinav.costs import (
    EnergyModel,
    Failure,
    ScenarioCostConfig,
    ScenarioCosts,
    Transition,
    failure_reason,
    is_unsafe,
)

KINDS = ("undulating", "hill", "directional")


def _transition(dz, dd=1.0, heading=0.0, phi=0.0, lib=np):
    arr = (lambda v: torch.tensor(v, dtype=torch.float64)) if lib is torch else np.asarray
    n = np.broadcast(np.asarray(dz), np.asarray(dd)).shape
    return Transition(
        dd=arr(np.broadcast_to(dd, n).astype(float)),
        dz=arr(np.broadcast_to(dz, n).astype(float)),
        crr=arr(np.full(n, 0.07)),
        v_soil=arr(np.full(n, 0.8)),
        heading=arr(np.broadcast_to(heading, n).astype(float)),
        phi=arr(np.broadcast_to(phi, n).astype(float)),
        dt=arr(np.full(n, 0.1)),
        unsafe=arr(np.zeros(n)),
    )


def test_power_terms_add_up():
    m = EnergyModel()
    c = m.config
    base = m.power(speed=0.0, accel=0.0, omega=0.0, pitch=0.0, crr=0.0, mu=0.0)
    assert base == pytest.approx(c.p_base)
    rolling = m.power(1.0, 0.0, 0.0, 0.0, 0.08, 0.0) - m.power(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert rolling == pytest.approx(50 * 9.81 * 0.08 / c.eta)
    climb = m.power(1.0, 0.0, 0.0, math.radians(10), 0.0, 0.0) - m.power(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert climb == pytest.approx(50 * 9.81 * math.sin(math.radians(10)) / c.eta)
    turn = m.power(0.0, 0.0, 1.0, 0.0, 0.0, 0.5) - base
    assert turn == pytest.approx(0.5 * 50 * 9.81 * 0.256 / c.eta)


def test_no_regeneration_downhill_and_braking():
    m = EnergyModel()
    steep_down = m.power(1.0, -2.0, 0.0, math.radians(-20), 0.01, 0.0)
    assert steep_down == pytest.approx(m.config.p_base + m.config.k_v)


def test_uphill_costs_more_than_downhill_same_segment():
    m = EnergyModel()
    assert m.segment_energy(5.0, 1.0, 0.07) > m.segment_energy(5.0, -1.0, 0.07)
    costs = ScenarioCosts()
    up, down = _transition(0.3), _transition(-0.3)
    for kind in KINDS:
        assert costs.cost(kind, up) > costs.cost(kind, down), kind


def test_segment_energy_equals_integrated_power_on_constant_slope():
    m = EnergyModel()
    horizontal, dz, v = 4.0, 0.5, 0.8
    pitch = math.atan2(dz, horizontal)
    duration = math.hypot(horizontal, dz) / v
    integrated = m.step_energy(v, 0.0, 0.0, pitch, 0.07, 0.45, duration)
    assert m.segment_energy(horizontal, dz, 0.07, speed=v) == pytest.approx(integrated)


def test_paper_costs_exact_values():
    c = ScenarioCosts(ScenarioCostConfig(kappa_up=10, kappa_down=2, beta_slope=1.0, beta_direction=0.5))
    t = _transition(0.2, dd=1.5)
    f = 0.07 / 0.07
    assert c.energy_cost(t) == pytest.approx(math.hypot(1.5, 0.2) * f * 1.2)
    assert c.hill_cost(t) == pytest.approx(10 * 0.2 * f)
    assert c.hill_cost(_transition(-0.2)) == pytest.approx(2 * 0.2 * f)
    assert c.terrain_cost(t) == pytest.approx(1.5 / 0.8 * 1.1)
    # against the grain costs 1 + kappa more, with it nothing extra
    assert c.direction_factor(np.pi, 0.0) == pytest.approx(1 + c.config.kappa_direction)
    assert c.direction_factor(0.0, 0.0) == pytest.approx(1.0)


def test_methodology_costs():
    c = ScenarioCosts()
    assert c.slope_asymmetry_cost(np.array(0.5)) > c.slope_asymmetry_cost(np.array(-0.5)) > 0
    assert c.surface_friction_cost(np.array(0.22)) > c.surface_friction_cost(np.array(0.015))
    assert c.distance_asymmetry_cost(np.array(2.0), np.array(1.5)) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="weight"):
        c.distance_asymmetry_cost(np.array(2.0), np.array(-1.0))


@pytest.mark.parametrize("kind", KINDS)
def test_costs_nonnegative_finite_on_random_steps_numpy_and_torch(kind):
    rng = np.random.default_rng(0)
    dz, dd = rng.uniform(-2, 2, 1000), rng.uniform(0, 1, 1000)
    heading, phi = rng.uniform(-4, 4, 1000), rng.uniform(-4, 4, 1000)
    c = ScenarioCosts()
    for lib in (np, torch):
        cost = c.cost(kind, _transition(dz, dd, heading, phi, lib=lib))
        cost = np.asarray(cost)
        assert np.isfinite(cost).all() and (cost >= 0).all()


@pytest.mark.parametrize("field, value, match", [("dd", -1.0, "dd must be >= 0"), ("dz", np.nan, "dz contains NaN"),
                                                 ("crr", -0.1, "crr"), ("v_soil", 0.0, "v_soil")])
def test_bad_transitions_raise(field, value, match):
    t = _transition(0.1)
    setattr(t, field, np.asarray(value))
    with pytest.raises(ValueError, match=match):
        ScenarioCosts().cost("hill", t)


def test_bad_energy_inputs_and_configs_raise():
    m = EnergyModel()
    with pytest.raises(ValueError, match="speed"):
        m.power(-1.0, 0.0, 0.0, 0.0, 0.07, 0.4)
    with pytest.raises(ValueError, match="pitch"):
        m.power(1.0, 0.0, 0.0, float("nan"), 0.07, 0.4)
    with pytest.raises(ValueError, match="kappa_up > kappa_down"):
        ScenarioCostConfig(kappa_up=1.0, kappa_down=2.0)
    with pytest.raises(ValueError, match="unknown scenario kind"):
        ScenarioCosts().cost("moon", _transition(0.1))


def test_rewards_penalise_cost():
    c = ScenarioCosts()
    cheap, dear = _transition(-0.1), _transition(0.3)
    for kind in KINDS:
        assert c.reward(kind, cheap) > c.reward(kind, dear)
        assert c.reward(kind, dear, cost=c.cost(kind, dear)) == c.reward(kind, dear)  # a passed cost is used as is
        assert c.reward(kind, dear, cost=0.0) == c.reward(kind, _transition(0.0), cost=0.0)
    unsafe = _transition(0.0)
    unsafe.unsafe = np.ones(1)
    assert c.reward("hill", unsafe) == pytest.approx(c.reward("hill", _transition(0.0)) - c.config.lambda_safety)


def test_unsafe_thresholds():
    deg = math.radians
    assert not is_unsafe(deg(24), deg(24), deg(19))
    assert is_unsafe(deg(26), 0.0, 0.0) and is_unsafe(0.0, deg(-26), 0.0) and is_unsafe(0.0, 0.0, deg(21))
    assert is_unsafe(0.0, 0.0, 0.0, restricted=True)
    got = is_unsafe(torch.tensor([0.0, deg(30)]), torch.zeros(2), torch.zeros(2))
    assert got.tolist() == [False, True]


def test_failure_reasons_each_detected():
    deg = math.radians
    pitch = np.array([0.0, deg(36), 0.0, 0.0, 0.0, 0.0])
    roll = np.array([0.0, 0.0, deg(41), 0.0, 0.0, 0.0])
    up_z = np.array([1.0, 0.8, 0.7, -0.5, 1.0, 1.0])
    progress = np.array([1.0, 1.0, 1.0, 1.0, 0.01, 1.0])
    off = np.array([False, False, False, False, False, True])
    got = failure_reason(pitch, roll, up_z, progress, elapsed=6.0, off_map=off)
    assert got.tolist() == [Failure.NONE, Failure.TIP, Failure.ROLL, Failure.FLIP, Failure.STUCK, Failure.OFF_MAP]
    assert failure_reason(0.0, 0.0, 1.0, 0.0, elapsed=1.0) == Failure.NONE  # too early to be stuck


def test_safety_rules_name_a_nan_input_unless_told_the_caller_checked():
    deg = math.radians
    pitch, roll = torch.tensor([0.0, deg(36), 0.0]), torch.tensor([0.0, 0.0, deg(41)])
    up_z, progress = torch.tensor([1.0, 0.8, 0.7]), torch.ones(3)
    for validate in (True, False):
        got = failure_reason(pitch, roll, up_z, progress, elapsed=6.0, validate=validate)
        assert got.dtype == torch.int64 and got.tolist() == [Failure.NONE, Failure.TIP, Failure.ROLL]
    nan = torch.tensor([float("nan"), 0.0, 0.0])
    with pytest.raises(ValueError, match="pitch"):
        failure_reason(nan, roll, up_z, progress, elapsed=6.0)
    with pytest.raises(ValueError, match="slope"):
        is_unsafe(nan, pitch, roll)
    assert failure_reason(nan, roll, up_z, progress, elapsed=6.0, validate=False).tolist()[1:] == [0, Failure.ROLL]
    assert is_unsafe(torch.zeros(3), pitch, roll, validate=False).tolist() == [False, True, True]
