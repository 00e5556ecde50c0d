"""Constraint tighteners (quasinav.safe.tightening) and the per-episode violation statistics."""

import math

import pytest
import torch
from scipy.stats import t as student_t
from tensordict import TensorDict

from quasinav.safe import (
    FixedTightening,
    IntegralTightening,
    NoTightening,
    PITightening,
    UCBTightening,
    ViolationStats,
    episode_violation_stats,
    make_tightener,
)

DELTA = 0.1


def _stats(rate, std=0.1, n=50):
    return ViolationStats(torch.zeros(n), rate_mean=rate, rate_std=std, n_episodes=n, n_steps=100 * n)


def test_no_tightening_is_zero():
    t = NoTightening(DELTA)
    for rate in (0.0, 0.05, 0.5, 1.0):
        out = t.update(_stats(rate))
        assert out.margin == 0.0 and out.limit == DELTA and out.gap == pytest.approx(rate - DELTA)


def test_ucb_scales_as_inverse_sqrt_n_and_vanishes_with_dispersion():
    t = UCBTightening(DELTA, alpha=0.05, m_max=0.09)
    m = {n: t.update(_stats(0.05, std=0.05, n=n)).margin for n in (100, 400, 1600)}
    q = {n: student_t.ppf(0.95, n - 1) for n in m}
    assert m[100] / m[400] == pytest.approx(2 * q[100] / q[400])
    assert m[400] / m[1600] == pytest.approx(2 * q[400] / q[1600])
    assert m[100] == pytest.approx(q[100] * 0.05 / 10)
    assert t.update(_stats(0.05, std=0.0, n=100)).margin == 0.0
    assert t.integral == 0.0  # no integral term


def test_ucb_below_n_min_is_conservative():
    t = UCBTightening(DELTA, n_min=10)
    assert t.update(_stats(0.05, n=5)).margin == t.m_max


def test_integral_rises_after_violation_and_decays_when_safe():
    t = IntegralTightening(DELTA, eta=0.5, m_max=0.05)
    assert t.update(_stats(0.14)).margin == 0.0  # the margin used now is the one before this batch
    m1 = t.update(_stats(0.14)).margin
    assert m1 == pytest.approx(0.02)
    m2 = t.update(_stats(0.06)).margin
    assert m2 == pytest.approx(0.04) and m2 > m1
    m3 = t.update(_stats(0.06)).margin
    assert m3 == pytest.approx(0.02) and m3 < m2
    for _ in range(10):
        m = t.update(_stats(0.0)).margin
    assert m == 0.0 and t.integral == 0.0  # never negative


def test_integral_average_violation_bound():
    """Def. 2: (1/K) sum_k e_k <= (m_{K+1} - m_1) / (eta K) on an unsaturated sequence."""
    eta = 0.5
    t = IntegralTightening(DELTA, eta=eta, m_max=0.099)
    gen = torch.Generator().manual_seed(0)
    rates = (DELTA - 0.004 + 0.02 * torch.randn(200, generator=gen)).clamp(0, 1).tolist()
    m1, clipped_at_zero = t.integral, 0
    for r in rates:
        before = t.integral
        t.update(_stats(r))
        clipped_at_zero += t.integral == 0.0 and before + eta * (r - DELTA) < 0
    assert t.saturations == 0 and clipped_at_zero > 0 and t.integral < t.m_max
    K = len(rates)
    mean_excess = sum(r - DELTA for r in rates) / K
    assert mean_excess <= (t.integral - m1) / (eta * K) + 1e-12


def test_pi_is_sum_and_capped():
    t = PITightening(DELTA, eta=0.5, m_max=0.05)
    for _ in range(20):
        out = t.update(_stats(0.3, std=0.5, n=20))
        assert 0.0 <= out.margin <= 0.05
        assert out.limit == pytest.approx(DELTA - out.margin)
    assert out.saturated and t.saturations > 0
    t = PITightening(DELTA, eta=0.5)
    t.update(_stats(0.12))
    out = t.update(_stats(0.12, std=0.1, n=50))
    assert out.margin == pytest.approx(out.ucb + out.integral)
    assert out.integral == pytest.approx(0.01)


def test_fixed_is_constant():
    t = FixedTightening(DELTA, margin=0.03)
    for rate in (0.0, 0.2):
        out = t.update(_stats(rate))
        assert out.margin == 0.03 and out.gap == pytest.approx(rate - 0.07)


@pytest.mark.parametrize("kind", ["none", "ucb", "integral", "pi", "fixed"])
def test_state_dict_round_trip(kind):
    kwargs = {"margin": 0.02} if kind == "fixed" else {}
    a = make_tightener(kind, DELTA, **kwargs)
    for r in (0.2, 0.15, 0.05):
        a.update(_stats(r))
    b = make_tightener(kind, DELTA, **kwargs)
    b.load_state_dict(a.state_dict())
    assert b.state_dict() == a.state_dict()
    assert a.update(_stats(0.12)) == b.update(_stats(0.12))
    with pytest.raises(ValueError, match="state keys"):
        b.load_state_dict({"bogus": 1})


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: NoTightening(0.0), "delta_v"),
        (lambda: NoTightening(1.0), "delta_v"),
        (lambda: PITightening(0.1, alpha=1.5), "alpha"),
        (lambda: PITightening(0.1, eta=-1.0), "eta"),
        (lambda: PITightening(0.1, m_max=0.1), "m_max"),
        (lambda: PITightening(0.1, n_min=1), "n_min"),
        (lambda: FixedTightening(0.1, margin=0.2), "margin"),
        (lambda: make_tightener("magic", 0.1), "kind"),
    ],
)
def test_bad_arguments_raise(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_episode_violation_stats():
    unsafe = torch.tensor([[1, 0, 0, 1, 1, 0], [0, 0, 0, 0, 1, 1]], dtype=torch.float32).unsqueeze(-1)
    done = torch.zeros(2, 6, 1, dtype=torch.bool)
    done[0, 1] = done[0, 3] = True
    td = TensorDict({("next", "unsafe"): unsafe, ("next", "done"): done}, batch_size=[2, 6])
    st = episode_violation_stats(td)
    # episodes: [1,0] [0,1] [1,0] | [0,0,0,0,1,1]
    assert st.rates.tolist() == pytest.approx([0.5, 0.5, 0.5, 1 / 3])
    assert st.n_episodes == 4 and st.n_steps == 12
    assert st.rate_mean == pytest.approx(5 / 12)  # step-weighted
    assert st.rate_std == pytest.approx(float(torch.tensor([0.5, 0.5, 0.5, 1 / 3]).std()))
    single = episode_violation_stats(td[0:1, :2])
    assert single.n_episodes == 1 and single.rate_std == 0.0 and math.isclose(single.rate_mean, 0.5)


def test_episode_violation_stats_rejects_negative_signal():
    td = TensorDict({("next", "cost"): -torch.ones(4, 1), ("next", "done"): torch.zeros(4, 1, dtype=torch.bool)}, [4])
    with pytest.raises(ValueError, match="non-negative"):
        episode_violation_stats(td, key=("next", "cost"))
