"""CPOStep: trust region, line-search acceptance and restore, NaN handling, recovery, determinism."""

import math

import pytest
import torch

from quasinav.objectives import CPOLoss
from quasinav.safe import CPOStep
from quasinav.validation.toy_cmdp import make_actor, make_critic, synthetic_batch

TARGET_KL = 0.01


def _setup(seed=0, distribution="tanh_normal"):
    torch.manual_seed(seed)
    actor = make_actor(3, 2, hidden=(16,), distribution=distribution)
    loss = CPOLoss(actor, make_critic(3), make_critic(3, "cost_value"))
    loss.set_keys(cost="unsafe")
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    batch = loss.estimate_advantages(synthetic_batch(actor, 3, [4, 32]))
    return actor, loss, batch


def _snapshot(actor):
    return [p.detach().clone() for p in actor.parameters()]


def _same(actor, snap):
    return all(torch.equal(p, s) for p, s in zip(actor.parameters(), snap))


class _Tampered:
    """Wraps a loss; every call after the first (i.e. every line-search trial) is altered."""

    def __init__(self, loss, alter):
        self.loss, self.alter, self.calls = loss, alter, 0

    def surrogates(self, td):
        out = self.loss.surrogates(td)
        self.calls += 1
        if self.calls > 1:
            self.alter(out)
        return out


@pytest.mark.parametrize("direction", ["cpo", "trpo", "pcpo"])
@pytest.mark.parametrize("c", [-0.2, -0.01, 0.0, 0.01, 0.05, 1.0])
def test_step_respects_trust_region_and_conditions(direction, c):
    actor, loss, batch = _setup()
    with torch.no_grad():
        before = loss.surrogates(batch)
    info = CPOStep(actor.parameters(), target_kl=TARGET_KL, direction=direction)(loss, batch, c)
    with torch.no_grad():
        after = loss.surrogates(batch)
    kl = float(after["kl"])
    assert kl <= TARGET_KL + 1e-6
    d_reward = float(after["surrogate_reward"] - before["surrogate_reward"])
    d_cost = float(after["surrogate_cost"] - before["surrogate_cost"])
    if info.accepted:
        assert kl == pytest.approx(info.kl, rel=1e-5, abs=1e-9)
        assert d_cost == pytest.approx(info.delta_cost, rel=1e-5, abs=1e-9)
        if direction != "trpo":
            assert d_cost <= max(-c, 0.0) + 1e-8
        if direction == "trpo" or info.case >= 2:
            assert d_reward >= 0
    else:
        assert kl == 0.0 and info.kl == 0.0
    if c == -0.2:  # comfortably feasible: a step must be found
        assert info.accepted and info.case in (2, 3) and info.kl > 0
    assert all(math.isfinite(v) for v in (info.q, info.r, info.s, info.lam, info.nu, info.cg_residual))


def test_fvp_subsample_takes_the_curvature_from_every_kth_sample():
    """On a batch whose every sample is repeated k times in a row, the strided subsample holds each sample once:
    the same curvature, so the same step as the full-batch FVP; on a plain batch the subsample's step differs."""
    k = 4
    steps = {}
    for name, stride, repeat in (("full", 1, True), ("strided", k, True), ("plain_full", 1, False),
                                 ("plain_strided", k, False)):
        actor, loss, batch = _setup()
        flat = batch.reshape(-1)
        if repeat:
            flat = flat[torch.arange(flat.numel()).repeat_interleave(k)]
        info = CPOStep(actor.parameters(), target_kl=TARGET_KL, fvp_subsample=stride)(loss, flat, c=-0.2)
        steps[name] = (info, torch.cat([p.detach().reshape(-1) for p in actor.parameters()]))
    assert steps["full"][0].accepted and steps["strided"][0].accepted
    torch.testing.assert_close(steps["strided"][1], steps["full"][1], atol=1e-6, rtol=1e-5)
    assert steps["strided"][0].q == pytest.approx(steps["full"][0].q, rel=1e-4)
    assert steps["plain_strided"][0].q != pytest.approx(steps["plain_full"][0].q, rel=1e-3)
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="fvp_subsample"):
            CPOStep(_setup()[0].parameters(), fvp_subsample=bad)


def test_line_search_failure_restores_params_exactly():
    actor, loss, batch = _setup()
    snap = _snapshot(actor)

    def worse(out):
        out["surrogate_reward"] = out["surrogate_reward"] - 1.0

    tampered = _Tampered(loss, worse)
    step = CPOStep(actor.parameters(), target_kl=TARGET_KL, backtrack_iters=7)
    info = step(tampered, batch, c=-0.2)
    assert not info.accepted and info.backtracks == 7 and tampered.calls == 1 + 7
    assert _same(actor, snap)


@pytest.mark.parametrize("field", ["kl", "surrogate_reward", "surrogate_cost"])
def test_nan_in_line_search_is_rejected_without_exception(field):
    actor, loss, batch = _setup()
    snap = _snapshot(actor)

    def nan(out):
        out[field] = out[field] * float("nan")

    info = CPOStep(actor.parameters(), target_kl=TARGET_KL)(_Tampered(loss, nan), batch, c=-0.2)
    assert not info.accepted and _same(actor, snap)


def test_nan_batch_skips_the_step():
    actor, loss, batch = _setup()
    snap = _snapshot(actor)
    batch["advantage"][0, 0] = float("nan")
    info = CPOStep(actor.parameters(), target_kl=TARGET_KL)(loss, batch, c=-0.2)
    assert info.case == -1 and not info.accepted and _same(actor, snap)


def test_recovery_lowers_cost():
    actor, loss, batch = _setup()
    with torch.no_grad():
        before = float(loss.surrogates(batch)["surrogate_cost"])
    info = CPOStep(actor.parameters(), target_kl=TARGET_KL)(loss, batch, c=1.0)
    with torch.no_grad():
        after = float(loss.surrogates(batch)["surrogate_cost"])
    assert info.case == 0 and info.accepted
    assert after < before
    assert info.predicted_delta_cost < 0


def test_b_zero_with_violation_skips_and_without_is_trpo():
    actor, loss, batch = _setup()
    batch["cost_advantage"] = torch.full_like(batch["cost_advantage"], 0.3)  # centred: b = 0
    snap = _snapshot(actor)
    info = CPOStep(actor.parameters(), target_kl=TARGET_KL)(loss, batch, c=0.1)
    assert info.case == -1 and not info.accepted and info.backtracks == 0 and _same(actor, snap)
    info = CPOStep(actor.parameters(), target_kl=TARGET_KL)(loss, batch, c=-0.1)
    assert info.case == 4 and info.accepted


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"target_kl": 0.0}, "target_kl"),
        ({"target_kl": -1.0}, "target_kl"),
        ({"backtrack_coeff": 1.0}, "backtrack_coeff"),
        ({"backtrack_iters": 0}, "backtrack_iters"),
        ({"direction": "ppo"}, "direction"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    actor, _, _ = _setup()
    with pytest.raises(ValueError, match=match):
        CPOStep(actor.parameters(), **kwargs)


def test_non_finite_gap_raises():
    actor, loss, batch = _setup()
    with pytest.raises(ValueError, match="c must be finite"):
        CPOStep(actor.parameters())(loss, batch, c=float("inf"))


def _three_updates(seed):
    actor, loss, batch = _setup(seed)
    step = CPOStep(actor.parameters(), target_kl=TARGET_KL)
    critics = [*loss.critic_network.parameters(), *loss.cost_critic_network.parameters()]
    optim = torch.optim.Adam(critics, lr=1e-3)
    logs = []
    for k in range(3):
        if k:
            batch = loss.estimate_advantages(synthetic_batch(actor, 3, [4, 32]))
        logs.append(step(loss, batch, c=0.02).to_dict())
        for _ in range(2):
            out = loss(batch)
            optim.zero_grad()
            sum(v for key, v in out.items() if key.startswith("loss_")).backward()
            optim.step()
        logs[-1].update({key: float(v.detach()) for key, v in out.items()})
    return [p.detach().clone() for p in loss.parameters()], logs


def test_determinism():
    prev = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        p1, log1 = _three_updates(5)
        p2, log2 = _three_updates(5)
    finally:
        torch.use_deterministic_algorithms(prev)
    assert all(torch.equal(a, b) for a, b in zip(p1, p2))
    assert log1 == log2
    assert any(entry["accepted"] for entry in log1)
