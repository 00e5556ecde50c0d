"""Unit tests of the quasimetric loss modules (quasinav.objectives)."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn

from quasinav.objectives import QuasimetricContrastiveLoss, QuasimetricCostLoss
from quasinav.quasimetrics import AsymmetricNormHead, IQEHead, StateActionEmbedding


def _val(t: torch.Tensor) -> float:
    return float(t.detach())


class _Identity(nn.Module):
    """e(s, a) = psi(s) = s: makes loss values computable by hand."""

    def forward(self, observation, action):
        return observation

    def embed_state(self, observation):
        return observation

    def transition(self, state_embedding, action):
        return state_embedding + action


def _pairs(obs, next_obs, **extra) -> TensorDict:
    n = obs.shape[0]
    act = torch.zeros(n, obs.shape[-1])
    return TensorDict(
        {"observation": obs, "action": act, "next": {"observation": next_obs, "action": act, **extra}},
        batch_size=[n],
    )


def _random_td(n=16, obs_dim=3, act_dim=2, seed=0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(n, obs_dim, generator=g),
            "action": torch.randn(n, act_dim, generator=g),
            "next": {
                "observation": torch.randn(n, obs_dim, generator=g),
                "action": torch.randn(n, act_dim, generator=g),
                "cost": torch.rand(n, 1, generator=g),
            },
            "future": {"observation": torch.randn(n, obs_dim, generator=g), "cost": 2 * torch.rand(n, generator=g)},
        },
        batch_size=[n],
    )


# ------------------------------------------------------------------ contrastive (paper) loss
HAND_OBS = torch.tensor([[0.0, 0.0], [1.0, 0.0]])
HAND_NEXT = torch.tensor([[1.0, 0.0], [1.0, 2.0]])


@pytest.mark.parametrize("reduction,pos,hinge", [("sum", 0.3125, 1.0), ("mean", 0.15625, 0.5)])
def test_contrastive_hand_computed(reduction, pos, hinge):
    # w = 0.75: d((0,0)->(1,0)) = 0.25, d((1,0)->(1,2)) = 0.5, d((1,0)->(0,0)) = 0.75
    loss = QuasimetricContrastiveLoss(
        _Identity(), AsymmetricNormHead(2, init_w=0.75), margin=1.0, reduction=reduction, negatives="roll"
    )
    out = loss(_pairs(HAND_OBS, HAND_NEXT))
    assert _val(out["loss_pos"]) == pytest.approx(pos)
    assert _val(out["loss_hinge"]) == pytest.approx(hinge)
    assert _val(out["dist_pos"]) == pytest.approx(0.375)
    assert _val(out["dist_neg"]) == pytest.approx(0.5)
    assert _val(out["neg_asymmetry"]) == pytest.approx(0.5)
    assert _val(out["hinge_active_fraction"]) == 1.0
    assert set(out.keys()) == set(loss.out_keys)


def test_contrastive_hinge_gradient_only_for_active_negatives():
    # margin 0.5: the negative (0,0)->(1,0) (d = 0.25) is active, (1,0)->(0,0) (d = 0.75) is not.
    obs = HAND_OBS.clone().requires_grad_(True)
    loss = QuasimetricContrastiveLoss(
        _Identity(), AsymmetricNormHead(2, init_w=0.75), margin=0.5, negatives="roll"
    )
    out = loss(_pairs(obs, HAND_NEXT))
    assert _val(out["hinge_active_fraction"]) == 0.5
    (grad,) = torch.autograd.grad(out["loss_hinge"], obs)
    # d/dx0 of relu(m - d(x0, x1)), d = w relu(x0 - x1) + (1 - w) relu(x1 - x0): +(1 - w) on coord 0
    # (x1 appears as the target of the active pair with gradient -(1 - w)); the inactive pair adds 0.
    torch.testing.assert_close(grad, torch.tensor([[0.25, 0.0], [-0.25, 0.0]]))
    loss_off = QuasimetricContrastiveLoss(
        _Identity(), AsymmetricNormHead(2, init_w=0.75), margin=0.2, negatives="roll"
    )
    (grad_off,) = torch.autograd.grad(loss_off(_pairs(obs, HAND_NEXT))["loss_hinge"], obs, allow_unused=True)
    assert grad_off is None or torch.count_nonzero(grad_off) == 0


def test_contrastive_sgd_step_decreases_positive_distance():
    torch.manual_seed(0)
    loss = QuasimetricContrastiveLoss(StateActionEmbedding(3, 2, 8, hidden=(16,)), AsymmetricNormHead(8))
    td = _random_td()
    before = loss(td)
    optim = torch.optim.SGD(loss.parameters(), lr=1e-2)
    before["loss_pos"].backward()
    optim.step()
    assert _val(loss(td)["dist_pos"]) < _val(before["dist_pos"])


def test_contrastive_ignores_cost_and_is_seed_deterministic():
    torch.manual_seed(0)
    loss = QuasimetricContrastiveLoss(StateActionEmbedding(3, 2, 8, hidden=(16,)), IQEHead(8, components=2))
    td = _random_td()
    torch.manual_seed(1)
    a = loss(td)
    td_other_cost = td.clone()
    td_other_cost["next", "cost"] = 100 * torch.rand(16, 1)
    torch.manual_seed(1)
    b = loss(td_other_cost)
    for key in ("loss_pos", "loss_hinge"):
        assert torch.equal(a[key], b[key])
    assert ("next", "cost") not in loss.in_keys


def test_contrastive_keys_and_dynamics_term():
    torch.manual_seed(0)
    loss = QuasimetricContrastiveLoss(
        StateActionEmbedding(3, 2, 8, hidden=(16,)), AsymmetricNormHead(8), dynamics_coeff=0.5
    )
    td = _random_td().rename_key_("observation", "obs")
    with pytest.raises(KeyError):
        loss(td)
    loss.set_keys(observation="obs")
    out = loss(td)
    assert "loss_dynamics" in out.keys() and _val(out["loss_dynamics"]) > 0
    with pytest.raises(ValueError, match="bogus"):
        loss.set_keys(bogus="x")
    with pytest.raises(ValueError, match="margin"):
        QuasimetricContrastiveLoss(_Identity(), AsymmetricNormHead(2), margin=0.0)


def test_contrastive_flattens_time_dimension():
    torch.manual_seed(0)
    loss = QuasimetricContrastiveLoss(StateActionEmbedding(3, 2, 8, hidden=(16,)), AsymmetricNormHead(8))
    td = _random_td(n=12).reshape(3, 4)
    out = loss(td)
    assert out["loss_pos"].shape == ()


# ------------------------------------------------------------------ cost-grounded loss
def test_cost_loss_hand_computed():
    # d = 0.5 |x - y|; edges 0->1 (cost 0.2) and 2->0 (cost 2); goals rolled: 0->0, 2->1
    loss = QuasimetricCostLoss(
        _Identity(), AsymmetricNormHead(1), epsilon=0.1, offset=1.0, beta=1.0, negatives="roll"
    )
    td = _pairs(torch.tensor([[0.0], [2.0]]), torch.tensor([[1.0], [0.0]]), cost=torch.tensor([0.2, 2.0]))
    out = loss(td)
    violation = (0.3**2 + 0.0) / 2
    assert _val(out["violation"]) == pytest.approx(violation)
    push = (F.softplus(torch.tensor(1.0)) + F.softplus(torch.tensor(0.5))) / 2
    assert _val(out["loss_push"]) == pytest.approx(float(push))
    assert _val(out["loss_constraint"]) == pytest.approx(0.01 * (violation - 0.01))
    assert _val(out["loss_lagrange"]) == pytest.approx(-0.01 * (violation - 0.01))
    assert _val(out["max_edge_ratio"]) == pytest.approx(2.5)
    assert set(out.keys()) == set(loss.out_keys)


@pytest.mark.parametrize("cost,direction", [(0.0, +1), (10.0, -1)])
def test_cost_loss_dual_update_direction(cost, direction):
    # cost 0 => violation > eps^2 => lambda must rise; cost 10 => no violation => lambda falls.
    torch.manual_seed(0)
    loss = QuasimetricCostLoss(StateActionEmbedding(3, 2, 8, hidden=(16,)), AsymmetricNormHead(8), epsilon=0.01)
    td = _random_td()
    td["next", "cost"] = torch.full((16, 1), cost)
    optim = torch.optim.SGD(loss.parameters(), lr=1.0)
    before = _val(loss.lagrange_multiplier)
    out = loss(td)
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    optim.step()
    assert direction * (_val(loss.lagrange_multiplier) - before) > 0


def test_cost_loss_gradients_are_separated():
    torch.manual_seed(0)
    loss = QuasimetricCostLoss(StateActionEmbedding(3, 2, 8, hidden=(16,)), AsymmetricNormHead(8))
    td = _random_td()
    td["next", "cost"] = torch.zeros(16, 1)
    out = loss(td)
    params = [p for n, p in loss.named_parameters() if n != "raw_lagrange"]
    assert all(g is None for g in torch.autograd.grad(out["loss_lagrange"], params, allow_unused=True))
    (g_raw,) = torch.autograd.grad(out["loss_constraint"], [loss.raw_lagrange], allow_unused=True)
    assert g_raw is None
    (g_raw,) = torch.autograd.grad(out["loss_lagrange"], [loss.raw_lagrange])
    constraint = out["violation"] - 0.25**2
    torch.testing.assert_close(g_raw, -constraint * torch.sigmoid(loss.raw_lagrange.detach()))


def test_cost_loss_rejects_bad_costs():
    loss = QuasimetricCostLoss(_Identity(), AsymmetricNormHead(1))
    obs = torch.tensor([[0.0], [1.0]])
    with pytest.raises(ValueError, match=r"non-negative, got -0\.5"):
        loss(_pairs(obs, obs, cost=torch.tensor([1.0, -0.5])))
    with pytest.raises(ValueError, match=r"one value per transition \(2\), got shape \(2, 3\)"):
        loss(_pairs(obs, obs, cost=torch.ones(2, 3)))
    with pytest.raises(ValueError, match="finite"):
        loss(_pairs(obs, obs, cost=torch.tensor([1.0, float("nan")])))
    with pytest.raises(ValueError, match="epsilon"):
        QuasimetricCostLoss(_Identity(), AsymmetricNormHead(1), epsilon=0.0)


def test_cost_loss_reads_only_the_cost_key():
    loss = QuasimetricCostLoss(_Identity(), AsymmetricNormHead(1))
    assert ("next", "reward") not in loss.in_keys
    obs = torch.tensor([[0.0], [1.0]])
    td = _pairs(obs, obs, my_cost=torch.tensor([1.0, 2.0]), reward=torch.tensor([-5.0, -5.0]))
    with pytest.raises(KeyError):
        loss(td)
    loss.set_keys(cost=("next", "my_cost"))
    assert torch.isfinite(loss(td)["loss_push"])


def test_cost_loss_multistep_and_dynamics():
    torch.manual_seed(0)
    loss = QuasimetricCostLoss(
        StateActionEmbedding(3, 2, 8, hidden=(16,)), IQEHead(8, components=2), multistep=True, dynamics_coeff=0.1
    )
    out = loss(_random_td())
    assert set(out.keys()) == set(loss.out_keys)
    assert loss.raw_lagrange.shape == (2,)
    total = sum(v for k, v in out.items() if k.startswith("loss_"))
    total.backward()
    assert torch.count_nonzero(loss.raw_lagrange.grad) == 2


def test_cost_loss_recovers_chain_costs():
    """6-state chain, forward and backward costs differ: d converges to the path costs."""
    torch.manual_seed(0)
    forward_cost = torch.tensor([1.0, 2.0, 0.5, 1.5, 1.0])
    backward_cost = torch.tensor([0.3, 0.6, 0.3, 0.6, 0.3])
    src = torch.cat([torch.arange(5), torch.arange(1, 6)])
    dst = torch.cat([torch.arange(1, 6), torch.arange(5)])
    cost = torch.cat([forward_cost, backward_cost])
    eye = torch.eye(6)
    td = _pairs(eye[src], eye[dst], cost=cost)
    loss = QuasimetricCostLoss(
        StateActionEmbedding(6, 6, 16, hidden=(64,)), AsymmetricNormHead(16), epsilon=0.02, offset=9.0, beta=1.0
    )
    optim = torch.optim.Adam(
        [{"params": [p for n, p in loss.named_parameters() if n != "raw_lagrange"], "lr": 3e-3},
         {"params": [loss.raw_lagrange], "lr": 1.0}]
    )
    for _ in range(800):
        out = loss(td)
        optim.zero_grad()
        sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        optim.step()
    with torch.no_grad():
        z = loss.embedding.embed_state(eye)
        d_edges = loss.head(z[src], z[dst])
        table = loss.head.pairwise(z, z)
    assert float((d_edges - cost).max()) <= 0.1
    assert float(table[0, 5]) == pytest.approx(float(forward_cost.sum()), rel=0.1)
    assert float(table[5, 0]) == pytest.approx(float(backward_cost.sum()), rel=0.1)


if __name__ == "__main__":
    pytest.main([__file__])
