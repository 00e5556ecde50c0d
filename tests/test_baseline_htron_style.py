"""The HTRON-style baseline: heavy-tailed TanhStudentT policy, sparse reward, REINFORCE loss and update."""

import json
import math

import pytest
import scipy.stats
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import TanhNormal

from quasinav.agent.algorithms import ALGORITHMS
from quasinav.agent.algorithms.htron_style import SPARSE_REWARD_KEY, HTRONActorUpdate, sparse_reward
from quasinav.agent.distributions import TanhStudentT
from quasinav.agent.learner import SHAPED_REWARD
from quasinav.agent.modules import DeterministicAction
from quasinav.config.compose import compose_config
from quasinav.config.schema import AlgoConfig
from quasinav.objectives import ReinforceLoss
from quasinav.training.loop import build, run

SMOKE = ["experiment=smoke", "logger=none", "algo=htron_style"]
LOW, HIGH = torch.tensor([-0.5, -1.2]), torch.tensor([1.0, 1.2])


def _dist(loc, scale, df=1.0, dtype=torch.float32):
    loc = torch.as_tensor(loc, dtype=dtype).reshape(-1, 1)
    return TanhStudentT(loc, torch.full_like(loc, scale), low=torch.tensor([-0.5], dtype=dtype),
                        high=torch.tensor([1.0], dtype=dtype), df=df)


# ---------------------------------------------------------------- the distribution
@pytest.mark.parametrize("df", [1.0, 2.0])
def test_tails_are_heavier_than_tanh_normal_at_the_same_scale(df):
    torch.manual_seed(0)
    loc, scale = torch.zeros(200_000, 2), torch.full((200_000, 2), 0.5)
    heavy = TanhStudentT(loc, scale, LOW, HIGH, df=df)
    pre = heavy.pre_tanh_sample()
    normal_tail = 2 * scipy.stats.norm.sf(5.0)  # P(|x - loc| > 5 scale) of the Tanh-Normal's Normal: 5.7e-7
    t_tail = 2 * scipy.stats.t.sf(5.0, df)  # 0.126 (Cauchy), 0.038 (df 2)
    assert ((pre - loc).abs() > 5 * scale).float().mean().item() == pytest.approx(t_tail, rel=0.05)
    assert t_tail > 1e4 * normal_tail
    # in action space: mass within 1% of the range from a bound
    near = lambda a: ((a - LOW < 0.01 * (HIGH - LOW)) | (HIGH - a < 0.01 * (HIGH - LOW))).float().mean().item()
    a_heavy, a_normal = heavy.sample(), TanhNormal(loc, scale, low=LOW, high=HIGH).sample()
    assert near(a_heavy) > 0.02 and near(a_normal) < 1e-4
    assert bool(((a_heavy >= LOW) & (a_heavy <= HIGH)).all())


@pytest.mark.parametrize("df", [1.0, 2.0])
@pytest.mark.parametrize("loc", [0.0, 1.5, -3.0])
def test_log_prob_is_a_density_plus_the_censored_tail_atoms(df, loc):
    d = _dist(loc, 0.5, df, dtype=torch.float64)
    # the open interval's density, integrated along a fine pre-tanh grid, plus the atoms' masses, is 1
    x = torch.linspace(-d.x_edge + 1e-9, d.x_edge - 1e-9, 200_001, dtype=torch.float64)
    a = d._squash(x).unsqueeze(-1)
    inside = torch.trapezoid(d.log_prob(a).exp(), a.squeeze(-1))
    lower, upper = d.atom_masses()
    assert (inside + lower + upper).item() == pytest.approx(1.0, abs=1e-6)
    # the atoms hold the Student-t tails beyond +-clip; an action at a bound is scored as its atom
    assert d.x_edge == pytest.approx(d.clip, abs=1e-9)  # float64: the atoms are the tails beyond clip
    assert upper.item() == pytest.approx(scipy.stats.t.sf((d.clip - loc) / 0.5, df), rel=1e-6)
    assert lower.item() == pytest.approx(scipy.stats.t.cdf((-d.clip - loc) / 0.5, df), rel=1e-6)
    assert d.log_prob(torch.tensor([[1.0]], dtype=torch.float64)).exp().item() == pytest.approx(upper.item())
    # numerical check: the density is the derivative of the action's CDF, F_t((atanh(u) - loc) / scale)
    probe = torch.tensor([-0.4, 0.0, 0.3, 0.9], dtype=torch.float64).unsqueeze(-1)
    h = 1e-6

    def cdf(v):
        u = (2 * (v - d.low) / d.span - 1).numpy()
        return scipy.stats.t.cdf((torch.atanh(torch.as_tensor(u)).numpy() - loc) / 0.5, df)

    numeric = (cdf(probe + h) - cdf(probe - h)) / (2 * h)
    assert d.log_prob(probe).exp().numpy() == pytest.approx(numeric.ravel(), rel=1e-5)


def test_float32_samples_are_scored_as_atoms_exactly_when_censored():
    d = TanhStudentT(torch.full((100_000, 2), 1.5), torch.full((100_000, 2), 0.5), LOW, HIGH)
    torch.manual_seed(1)
    x = d.pre_tanh_sample()
    torch.manual_seed(1)
    a = d.sample()
    _, lower, upper = d.atoms(a)
    rounding = (x.abs() - d.x_edge).abs() < 1e-5  # where float32 rounding may decide
    assert torch.equal(lower[~rounding], (x <= -d.x_edge)[~rounding])
    assert torch.equal(upper[~rounding], (x >= d.x_edge)[~rounding]) and rounding.sum() < 5
    assert d.clip - d.x_edge < 1e-3
    assert torch.isfinite(d.log_prob(a)).all()
    assert upper.float().mean().item() == pytest.approx(d.atom_masses()[1][0, 0].item(), abs=0.003)


def test_bad_tail_index_is_refused_naming_it():
    with pytest.raises(ValueError, match="df must be one of .* got 3"):
        TanhStudentT(torch.zeros(1, 2), torch.ones(1, 2), df=3)


# ---------------------------------------------------------------- the actor
def _actor(prior_key="goal_vector", df=1.0):
    algo = OmegaConf.structured(AlgoConfig(hidden=16, student_t_df=df))  # every other setting at its default
    torch.manual_seed(0)
    return HTRONActorUpdate.make_actor("policy_input", 5, LOW, HIGH, algo, prior_key)


def _inputs(n=6):
    g = torch.Generator().manual_seed(3)
    return TensorDict({"policy_input": torch.randn(n, 5, generator=g),
                       "goal_vector": torch.randn(n, 3, generator=g)}, [n])


@pytest.mark.parametrize("prior_key", ["goal_vector", None])
def test_actor_samples_under_random_and_is_the_deployment_map_under_deterministic(prior_key):
    actor = _actor(prior_key)
    td = _inputs()
    with set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(5)
        first = actor(td.clone())
        torch.manual_seed(5)
        again = actor(td.clone())
    assert torch.equal(first["action"], again["action"])  # seeded sampling is reproducible
    assert bool(((first["action"] >= LOW) & (first["action"] <= HIGH)).all())
    dist = actor.get_dist(first)
    assert isinstance(dist, TanhStudentT)
    assert torch.allclose(dist.log_prob(first["action"]), first["action_log_prob"])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        det = actor(td.clone())["action"]
        assert torch.equal(det, actor(td.clone())["action"])
    assert torch.equal(det, DeterministicAction(actor, LOW, HIGH)(td.clone())["action"])
    assert not torch.equal(det, first["action"])


def test_untrained_residual_keeps_the_pursuit_prior_as_the_deterministic_action():
    actor = _actor("goal_vector")
    last = actor.module[0].module.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    td = _inputs()
    det = DeterministicAction(actor, LOW, HIGH)(td.clone())["action"]
    prior = actor.module[0].module.prior(td["goal_vector"])
    unit = (2 * (prior - LOW) / (HIGH - LOW) - 1).clamp(-0.95, 0.95)
    assert torch.allclose(det, LOW + (HIGH - LOW) * (unit + 1) / 2, atol=1e-6)


# ---------------------------------------------------------------- reward, returns, loss
def test_sparse_reward_by_hand():
    # steps: success at s'; a flip (terminated, not success); a timeout (truncated); an ordinary step
    success = torch.tensor([[True], [False], [False], [False]])
    done = torch.tensor([[True], [True], [True], [False]])
    assert sparse_reward(success, done).flatten().tolist() == [1.0, -1.0, -1.0, 0.0]
    batch = TensorDict({"next": TensorDict({"success": success, "done": done, "reward": torch.full((4, 1), 7.0)},
                                           [4])}, [4])
    update = HTRONActorUpdate(ReinforceLoss(_actor()), _actor(), lr=1e-3, steps=1, max_grad_norm=1.0)
    update.write_reward(batch)
    assert batch["next", SHAPED_REWARD].flatten().tolist() == [1.0, -1.0, -1.0, 0.0]
    assert (batch["next", "reward"] == 7.0).all()  # the env's reward is never rewritten
    assert SPARSE_REWARD_KEY == SHAPED_REWARD


def _episodes():
    """Two envs, T = 4: env 0 succeeds at step 1 (then masked steps), env 1 fails at its last step."""
    r = torch.tensor([[0.0, 1.0, 9.0, 9.0], [0.0, 0.0, 0.0, -1.0]]).unsqueeze(-1)
    done = torch.tensor([[False, True, True, True], [False, False, False, True]]).unsqueeze(-1)
    td = _inputs(8).reshape(2, 4)
    td["next"] = TensorDict({"sparse": r, "done": done}, [2, 4])
    return td, torch.tensor([[True, True, False, False], [True, True, True, True]])


def test_monte_carlo_returns_and_loss_by_hand_with_set_keys():
    actor = _actor()
    loss = ReinforceLoss(actor).make_value_estimator(gamma=0.5)
    loss.set_keys(reward="sparse", sample_log_prob="action_log_prob")  # forwarded to the return estimator
    batch, mask = _episodes()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        actor(batch)
    loss.value_estimator(batch)
    expected = [[0.5, 1.0], [-0.125, -0.25, -0.5, -1.0]]
    assert [batch["value_target"][i][mask[i]].flatten().tolist() for i in range(2)] == expected
    flat = batch[mask]
    out = loss(flat)
    ret = torch.tensor([0.5, 1.0, -0.125, -0.25, -0.5, -1.0])
    lp = actor.get_dist(flat).log_prob(flat["action"])
    assert out["loss_objective"].item() == pytest.approx((-(lp * (ret - ret.mean()))).mean().item(), rel=1e-6)
    assert out["mean_return"].item() == pytest.approx(ret.mean().item())
    assert abs(out["kl_approx"].item()) < 1e-5  # the same actor collected the batch
    with pytest.raises(ValueError, match="not an accepted tensordict key"):
        loss.set_keys(cost="unsafe")
    with pytest.raises(ValueError, match="baseline must be one of .* got 'ema'"):
        ReinforceLoss(actor, baseline="ema")


# ---------------------------------------------------------------- config, learner, training
def test_config_composes_with_no_tightening_and_the_pursuit_prior():
    cfg = compose_config("train", ["algo=htron_style"])
    assert (cfg.algo.name.name, cfg.tightening.kind.name, cfg.algo.pursuit_prior) == ("htron_style", "none", True)
    assert (cfg.algo.student_t_df, cfg.algo.reinforce_steps, cfg.algo.route.name) == (1.0, 1, "none")
    cls = ALGORITHMS["htron_style"]
    assert (cls.constrained, cls.trains_critics, cls.own_reward, cls.learns) == (False, False, True, True)


@pytest.mark.parametrize("override, message", [
    ("algo.student_t_df=3", r"algo.student_t_df must be one of \(1.0, 2.0\) .* got 3"),
    ("algo.reinforce_steps=0", "algo.reinforce_steps must be > 0, got 0"),
    ("algo.reinforce_max_grad_norm=-1", "algo.reinforce_max_grad_norm must be > 0, got -1"),
])
def test_bad_config_is_refused_naming_the_value(override, message):
    with pytest.raises(ValueError, match=message):
        compose_config("train", ["algo=htron_style", override])


def test_a_tightener_is_refused():
    with pytest.raises(ValueError, match="tightening.kind must be none, got 'pi'"):
        build(compose_config("train", [*SMOKE, "tightening=pi"]))


def test_one_update_changes_the_actor_only_and_reads_the_sparse_reward():
    env, learner = build(compose_config("train", [*SMOKE, "algo.reinforce_steps=2"]))
    torch.manual_seed(0)
    batch, mask = learner.collect(env, 20)
    env.close()
    actor_before = [p.detach().clone() for p in learner.actor.parameters()]
    critic_before = [p.detach().clone() for p in learner.critic.parameters()]
    metrics = learner.update(batch, mask)
    assert set(metrics) >= {"reinforce/loss_objective", "reinforce/mean_return", "reinforce/grad_norm"}
    assert not any(k.startswith("critic") for k in metrics)
    assert any(not torch.equal(a, p) for a, p in zip(actor_before, learner.actor.parameters()))
    assert all(torch.equal(c, p) for c, p in zip(critic_before, learner.critic.parameters()))
    reward = batch["next", SHAPED_REWARD][mask]
    assert set(reward.unique().tolist()) <= {-1.0, 0.0, 1.0}
    assert reward.abs().sum().item() == batch["next", "done"][mask].sum().item()  # one +-1 per finished episode
    assert metrics["reinforce/kl_approx"] != 0.0  # the second step moved away from the collecting actor
    assert abs(metrics["reinforce/mean_return"]) <= 1.0  # returns of the sparse reward, not of the env's
    state = learner.actor_update.state_dict()
    learner.actor_update.load_state_dict(state)
    assert set(state) == {"optim"} and state["optim"]["state"]


def test_smoke_training_writes_the_evaluation(tmp_path):
    out = run(compose_config("train", SMOKE), tmp_path)
    assert out["status"] == "completed" and out["iterations"] == 2 and out["frames"] > 0
    record = json.loads((tmp_path / "eval.json").read_text())
    assert math.isfinite(record["metrics"]["violation_rate"]) and record["episodes"] == 2
