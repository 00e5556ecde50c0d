"""PPOLagrangianLoss and the Lagrange-multiplier controllers."""

import pytest
import torch

from torchrl.objectives.utils import ValueEstimators

from quasinav.objectives import CPOLoss, PPOLagrangianLoss
from quasinav.safe import LagrangeMultiplier, PIDLagrangeMultiplier, flat_grad
from quasinav.validation.toy_cmdp import make_actor, make_critic, synthetic_batch


def test_plain_multiplier_is_projected_dual_ascent():
    m = LagrangeMultiplier(lr=2.0, max_value=0.3)
    assert m.update(0.05) == pytest.approx(0.1)
    assert m.update(0.05) == pytest.approx(0.2)
    assert m.update(1.0) == 0.3  # capped
    assert m.update(-10.0) == 0.0  # never negative


def test_pid_multiplier_terms():
    integral_only = PIDLagrangeMultiplier(kp=0.0, ki=1.0, kd=0.0)
    assert [integral_only.update(0.1) for _ in range(3)] == pytest.approx([0.1, 0.2, 0.3])
    p_only = PIDLagrangeMultiplier(kp=1.0, ki=0.0, kd=0.0, alpha_p=0.5)
    assert p_only.update(0.2) == pytest.approx(0.1)  # EMA of the gap
    d_only = PIDLagrangeMultiplier(kp=0.0, ki=0.0, kd=10.0, alpha_d=0.0, delay=1)
    assert d_only.update(0.1) == pytest.approx(1.0)  # rising gap
    assert d_only.update(0.05) == 0.0  # falling gap: D term is one-sided


@pytest.mark.parametrize("build", [lambda: LagrangeMultiplier(lr=0.5), lambda: PIDLagrangeMultiplier(delay=3)])
def test_multiplier_state_dict_round_trip(build):
    a, b = build(), build()
    for gap in (0.1, 0.3, -0.05, 0.2):
        a.update(gap)
    b.load_state_dict(a.state_dict())
    assert b.update(0.07) == a.update(0.07)


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: LagrangeMultiplier(lr=-1.0), "lr"),
        (lambda: PIDLagrangeMultiplier(ki=-0.1), "ki"),
        (lambda: PIDLagrangeMultiplier(alpha_p=1.0), "alpha_p"),
        (lambda: PIDLagrangeMultiplier(delay=0), "delay"),
        (lambda: LagrangeMultiplier().update(float("nan")), "gap"),
    ],
)
def test_bad_arguments_raise(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def _setup(lam):
    torch.manual_seed(0)
    actor = make_actor(3, 2, hidden=(8,), distribution="tanh_normal")
    critic, cost_critic = make_critic(3), make_critic(3, "cost_value")
    mult = LagrangeMultiplier(init=lam)
    ppo = PPOLagrangianLoss(actor, critic, cost_critic, multiplier=mult, entropy_bonus=False)
    ppo.set_keys(cost="unsafe")
    ppo.make_value_estimator(gamma=0.99, lmbda=0.95)
    batch = synthetic_batch(actor, 3, [4, 16])
    return actor, critic, cost_critic, ppo, batch


@pytest.mark.parametrize("lam", [0.0, 0.7, 3.0])
def test_policy_gradient_is_the_lagrangian_of_the_cpo_surrogates(lam):
    """At the old policy the PPO clip is inactive: grad = -(g - lam b) / (1 + lam)."""
    actor, critic, cost_critic, ppo, batch = _setup(lam)
    out = ppo(batch)
    params = list(actor.parameters())
    grad_ppo = flat_grad(out["loss_objective"], params)
    cpo = CPOLoss(actor, critic, cost_critic)
    cpo.set_keys(cost="unsafe")
    cpo.make_value_estimator(gamma=0.99, lmbda=0.95)
    sur = cpo.surrogates(cpo.estimate_advantages(batch.copy()))
    g = flat_grad(sur["surrogate_reward"], params, retain_graph=True)
    b = flat_grad(sur["surrogate_cost"], params)
    torch.testing.assert_close(grad_ppo, -(g - lam * b) / (1 + lam), rtol=1e-4, atol=1e-6)
    assert float(out["lagrange_multiplier"]) == pytest.approx(lam)


def test_outputs_and_multiplier_is_read_at_forward_time():
    actor, _, cost_critic, ppo, batch = _setup(0.0)
    out0 = ppo(batch)
    assert {"loss_objective", "loss_critic", "loss_cost_critic", "lagrange_multiplier"} <= set(out0.keys())
    out0["loss_cost_critic"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in cost_critic.parameters())
    ppo.multiplier.update(5.0)
    out1 = ppo(batch)
    assert float(out1["lagrange_multiplier"]) == pytest.approx(5.0)
    grad0 = flat_grad(ppo(batch)["loss_objective"], list(actor.parameters()))
    ppo.multiplier.update(-100.0)
    grad1 = flat_grad(ppo(batch)["loss_objective"], list(actor.parameters()))
    assert not torch.allclose(grad0, grad1)


def test_only_gae_is_supported():
    _, _, _, ppo, _ = _setup(0.0)
    with pytest.raises(ValueError, match="GAE"):
        ppo.make_value_estimator(ValueEstimators.TD0)
