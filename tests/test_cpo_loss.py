"""CPOLoss: cost GAE against a hand reference, advantage preprocessing, keys and outputs."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives.utils import ValueEstimators

from quasinav.objectives import CPOLoss
from quasinav.safe import flat_grad
from quasinav.validation.toy_cmdp import make_actor, make_critic, synthetic_batch

GAMMA, LMBDA, C_GAMMA, C_LMBDA = 0.9, 0.8, 0.95, 0.7


def _loss(cost_key="unsafe"):
    torch.manual_seed(0)
    actor = make_actor(3, 2, hidden=(8,), distribution="tanh_normal")
    loss = CPOLoss(actor, make_critic(3), make_critic(3, "cost_value"))
    loss.set_keys(cost=cost_key)
    loss.make_value_estimator(gamma=GAMMA, lmbda=LMBDA, cost_gamma=C_GAMMA, cost_lmbda=C_LMBDA)
    return actor, loss


def _reference_gae(signal, v, v_next, done, terminated, gamma, lmbda):
    """Backward recursion over one trajectory row: bootstrap unless terminated, cut at done."""
    T = len(signal)
    adv = [0.0] * T
    running = 0.0
    for t in reversed(range(T)):
        delta = signal[t] + gamma * (0.0 if terminated[t] else v_next[t]) - v[t]
        running = delta + (0.0 if done[t] else gamma * lmbda * running)
        adv[t] = running
    return adv


def _batch_with_truncation_and_termination(actor):
    torch.manual_seed(1)
    td = synthetic_batch(actor, 3, [2, 6])
    done = torch.zeros(2, 6, 1, dtype=torch.bool)
    terminated = torch.zeros_like(done)
    done[0, 2] = True  # truncation: bootstrap from V(s_3')
    done[1, 3] = terminated[1, 3] = True  # termination: no bootstrap
    td["next", "done"], td["next", "terminated"] = done, terminated
    td["next", "unsafe"] = torch.rand(2, 6, 1)  # a soft cost, to exercise the arithmetic
    return td


def test_cost_gae_matches_hand_reference():
    actor, loss = _loss()
    td = loss.estimate_advantages(_batch_with_truncation_and_termination(actor))
    with torch.no_grad():
        for net, sig_key, adv_key, tgt_key, val_key, g, lm in (
            (loss.cost_critic_network, "unsafe", "cost_advantage", "cost_value_target", "cost_value", C_GAMMA, C_LMBDA),
            (loss.critic_network, "reward", "advantage", "value_target", "state_value", GAMMA, LMBDA),
        ):
            v = net(td.select("observation").copy())[val_key][..., 0]
            v_next = net(TensorDict({"observation": td["next", "observation"]}, [2, 6]))[val_key][..., 0]
            for row in range(2):
                ref = _reference_gae(
                    td["next", sig_key][row, :, 0].tolist(),
                    v[row].tolist(),
                    v_next[row].tolist(),
                    td["next", "done"][row, :, 0].tolist(),
                    td["next", "terminated"][row, :, 0].tolist(),
                    g,
                    lm,
                )
                torch.testing.assert_close(td[adv_key][row, :, 0], torch.tensor(ref), rtol=1e-5, atol=1e-6)
                torch.testing.assert_close(td[tgt_key][row, :, 0], torch.tensor(ref) + v[row], rtol=1e-5, atol=1e-6)


def test_termination_and_truncation_differ():
    """Same data, only the terminated flag flipped at a done step: the advantage there must change."""
    actor, loss = _loss()
    td = _batch_with_truncation_and_termination(actor)
    td_term = td.clone()
    td_term["next", "terminated"][0, 2] = True
    a = loss.estimate_advantages(td)["cost_advantage"][0, 2]
    b = loss.estimate_advantages(td_term)["cost_advantage"][0, 2]
    v_next = loss.cost_critic_network(TensorDict({"observation": td["next", "observation"][0, 2]}, []))["cost_value"]
    torch.testing.assert_close(a - b, C_GAMMA * v_next.detach())


def _grads(loss, actor, td):
    out = loss.surrogates(td)
    params = list(actor.parameters())
    return (
        flat_grad(out["surrogate_reward"], params, retain_graph=True),
        flat_grad(out["surrogate_cost"], params),
    )


def test_cost_advantage_centred_not_scaled():
    actor, loss = _loss()
    td = loss.estimate_advantages(synthetic_batch(actor, 3, [4, 16]))
    g, b = _grads(loss, actor, td)
    scaled = td.clone()
    scaled["cost_advantage"] = 10 * td["cost_advantage"] + 3.0
    scaled["advantage"] = 10 * td["advantage"] + 3.0
    g2, b2 = _grads(loss, actor, scaled)
    torch.testing.assert_close(b2, 10 * b)  # cost: shift removed, scale kept
    torch.testing.assert_close(g2, g, rtol=1e-4, atol=1e-6)  # reward: standardised
    assert b.abs().sum() > 0


def test_surrogates_at_old_policy():
    actor, loss = _loss()
    td = loss.estimate_advantages(synthetic_batch(actor, 3, [4, 16]))
    out = loss.surrogates(td)
    assert float(out["kl"].detach()) == pytest.approx(0.0, abs=1e-6)
    torch.testing.assert_close(out["ratio"], torch.ones_like(out["ratio"]), rtol=1e-5, atol=1e-5)
    assert float(out["surrogate_cost"].detach()) == pytest.approx(0.0, abs=1e-6)  # centred


def test_only_critic_terms_are_losses():
    actor, loss = _loss()
    td = synthetic_batch(actor, 3, [4, 16])
    out = loss(td)
    assert set(out.keys()) == set(loss.out_keys)
    assert sorted(k for k in out.keys() if k.startswith("loss_")) == ["loss_cost_critic", "loss_critic"]
    total = sum(v for k, v in out.items() if k.startswith("loss_"))
    total.backward()
    assert all(p.grad is None for p in actor.parameters())
    critic_grads = [p.grad for p in loss.critic_network.parameters()] + [
        p.grad for p in loss.cost_critic_network.parameters()
    ]
    assert all(g is not None and g.abs().sum() > 0 for g in critic_grads)
    assert out["surrogate_cost"].requires_grad and out["kl"].requires_grad
    assert "advantage" not in td.keys()  # forward works on a copy


def test_cost_key_is_configurable():
    actor, loss = _loss(cost_key="cost")
    assert loss.cost_value_estimator.tensor_keys.reward == "cost"
    loss.set_keys(cost="unsafe")
    assert loss.cost_value_estimator.tensor_keys.reward == "unsafe"
    with pytest.raises(ValueError, match="bogus"):
        loss.set_keys(bogus="x")
    td = synthetic_batch(actor, 3, [2, 8])
    with pytest.raises(KeyError, match="cost"):
        CPOLoss(actor, make_critic(3), make_critic(3, "cost_value")).estimate_advantages(td)  # reads "cost"


def test_value_estimator_and_args_validation():
    _, loss = _loss()
    with pytest.raises(ValueError, match="GAE"):
        loss.make_value_estimator(ValueEstimators.TD0)
    with pytest.raises(ValueError, match="critic_l2"):
        CPOLoss(loss.actor_network, loss.critic_network, loss.cost_critic_network, critic_l2=-1.0)
