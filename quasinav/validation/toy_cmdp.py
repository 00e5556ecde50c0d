"""A one-step Gaussian CMDP for validating CPO and the tighteners: violation rate and return
are known in closed form for every policy.

Action ``a in R^2`` from a state-independent Gaussian policy (init ``mu = 0, sigma = 0.5``);
reward ``-(a0 - 2)^2 - (a1 - 1)^2``; unsafe indicator ``1{a0 > 1}``; constraint
``P(a0 > 1) <= delta_v``. The true violation rate and expected return are known in closed form,
so every iteration's policy can be scored exactly. With ``horizon > 1`` each episode is
``horizon`` independent draws (per-step rate constraint, GAE advantages over the episode), which
checks the rate units of ``c`` on multi-step data. The full pipeline runs on it: ``CPOLoss`` with
both GAEs (cost key ``unsafe``), ``episode_violation_stats``, a tightener, ``CPOStep`` and critic
updates. Also provides the small networks and synthetic on-policy batches used by tests and
``scripts/bench_cpo.py``.

Example:
    >>> from quasinav.safe import NoTightening
    >>> run = run_toy_cmdp(NoTightening(0.1), seed=0, iterations=3, n_samples=50)
    >>> len(run.true_rate), 0 <= run.true_rate[-1] <= 1
    (3, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, TanhNormal, ValueOperator

from quasinav.objectives.cpo import CPOLoss

from quasinav.safe.violation_stats import episode_violation_stats
from quasinav.safe.step import CPOStep
from quasinav.safe.tightening import ConstraintTightener

__all__ = ["ToyRun", "make_actor", "make_critic", "synthetic_batch", "sample_toy_batch", "run_toy_cmdp"]

UNSAFE_KEY = "unsafe"


class _ConstantLoc(torch.nn.Module):
    """A state-independent mean: ``loc`` broadcast to the observation batch (a new tensor, not a view)."""

    def __init__(self, act_dim: int):
        super().__init__()
        self.loc = torch.nn.Parameter(torch.zeros(act_dim))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.zeros_like(obs[..., :1]) + self.loc


def make_actor(
    obs_dim: int,
    act_dim: int,
    hidden: Sequence[int] | None = None,
    *,
    distribution: str = "normal",
    init_scale: float = 0.5,
) -> ProbabilisticActor:
    """Gaussian actor with a state-independent ``log sigma`` parameter (keys ``loc``/``scale``/``action``).

    ``hidden=None`` gives a state-independent mean; otherwise an MLP mean. ``distribution`` is
    ``"normal"`` (``IndependentNormal``) or ``"tanh_normal"`` (``TanhNormal`` on [-1, 1]).
    """
    dists = {"normal": IndependentNormal, "tanh_normal": TanhNormal}
    if distribution not in dists:
        raise ValueError(f"distribution must be one of {sorted(dists)}, got {distribution!r}")
    mean = _ConstantLoc(act_dim) if hidden is None else MLP(obs_dim, act_dim, num_cells=list(hidden))
    net = torch.nn.Sequential(mean, AddStateIndependentNormalScale(act_dim, init_value=math.log(init_scale)))
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=dists[distribution],
        return_log_prob=True,
        default_interaction_type=ExplorationType.RANDOM,
    )


def make_critic(obs_dim: int, out_key: str = "state_value", hidden: Sequence[int] = (16,)) -> ValueOperator:
    """MLP value network reading ``observation`` and writing ``out_key``."""
    return ValueOperator(MLP(obs_dim, 1, num_cells=list(hidden)), in_keys=["observation"], out_keys=[out_key])


@torch.no_grad()
def synthetic_batch(actor: ProbabilisticActor, obs_dim: int, shape: Sequence[int], p_unsafe: float = 0.2) -> TensorDict:
    """A random on-policy batch of batch size ``shape`` (time last), uses the global torch RNG.

    Random observations, actions sampled from ``actor``, rewards correlated with the first action
    dimension, unsafe flags ``~ Bernoulli(p_unsafe)`` made more likely by large second action
    dimensions, and random terminations/truncations.
    """
    shape = torch.Size(shape)
    obs = torch.randn(*shape, obs_dim)
    td = TensorDict({"observation": obs}, batch_size=shape)
    with set_exploration_type(ExplorationType.RANDOM):
        actor(td)
    act = td["action"]
    unsafe = (torch.rand(*shape, 1) < p_unsafe * (1 + torch.tanh(act[..., -1:]))).float()
    terminated = torch.rand(*shape, 1) < 0.05
    done = terminated | (torch.rand(*shape, 1) < 0.05)
    td["next"] = TensorDict(
        {
            "observation": obs + 0.1 * torch.randn_like(obs),
            "reward": act[..., :1] + 0.1 * torch.randn(*shape, 1),
            UNSAFE_KEY: unsafe,
            "done": done,
            "terminated": terminated,
        },
        batch_size=shape,
    )
    return td


def _reward(action: torch.Tensor) -> torch.Tensor:
    return -(action[..., :1] - 2) ** 2 - (action[..., 1:2] - 1) ** 2


@torch.no_grad()
def sample_toy_batch(actor: ProbabilisticActor, n_samples: int, horizon: int = 1) -> TensorDict:
    """``n_samples // horizon`` episodes of ``horizon`` steps (batch size ``[episodes, horizon]``).

    Every step is an independent draw of the one-step problem; the observation is the fraction of
    the episode left (the actor ignores it, the critics can use it). Episodes terminate at the end.
    """
    if horizon < 1 or n_samples < horizon:
        raise ValueError(f"need 1 <= horizon <= n_samples, got horizon={horizon!r}, n_samples={n_samples!r}")
    shape = (n_samples // horizon, horizon)
    t = torch.arange(horizon, dtype=torch.float32).expand(shape).unsqueeze(-1)
    td = TensorDict({"observation": 1 - t / horizon}, batch_size=shape)
    with set_exploration_type(ExplorationType.RANDOM):
        actor(td)
    last = (t == horizon - 1).expand(*shape, 1)
    td["next"] = TensorDict(
        {
            "observation": 1 - (t + 1) / horizon,
            "reward": _reward(td["action"]),
            UNSAFE_KEY: (td["action"][..., :1] > 1).float(),
            "done": last.clone(),
            "terminated": last.clone(),
        },
        batch_size=shape,
    )
    return td


@torch.no_grad()
def _true_metrics(actor: ProbabilisticActor) -> tuple[float, float]:
    dist = actor.get_dist(TensorDict({"observation": torch.ones(1)}, batch_size=[]))
    mu, sigma = dist.mean.double(), dist.stddev.double()
    rate = 0.5 * math.erfc(float((1 - mu[0]) / sigma[0]) / math.sqrt(2))
    ret = -float((mu[0] - 2) ** 2 + sigma[0] ** 2 + (mu[1] - 1) ** 2 + sigma[1] ** 2)
    return rate, ret


@dataclass
class ToyRun:
    """Per-iteration records: true rate and return of the policy *after* each update, and the margin."""

    true_rate: list[float] = field(default_factory=list)
    expected_return: list[float] = field(default_factory=list)
    margin: list[float] = field(default_factory=list)
    case: list[int] = field(default_factory=list)
    accepted: list[bool] = field(default_factory=list)

    def violation_frequency(self, delta_v: float, start: int) -> float:
        """Fraction of iterations ``>= start`` whose true rate exceeds ``delta_v``."""
        late = self.true_rate[start:]
        return sum(r > delta_v for r in late) / len(late)


def run_toy_cmdp(
    tightener: ConstraintTightener,
    *,
    seed: int,
    iterations: int = 150,
    n_samples: int = 200,
    horizon: int = 1,
    target_kl: float = 0.01,
    cg_damping: float = 1e-3,
    critic_steps: int = 2,
) -> ToyRun:
    """Train CPO with ``tightener`` on the toy CMDP (constraint ``tightener.delta_v``) and record it."""
    torch.manual_seed(seed)
    actor = make_actor(1, 2)
    critic, cost_critic = make_critic(1, hidden=()), make_critic(1, "cost_value", hidden=())
    loss = CPOLoss(actor, critic, cost_critic)
    loss.set_keys(cost=UNSAFE_KEY)
    loss.make_value_estimator(gamma=0.99, lmbda=0.95, cost_gamma=1.0, cost_lmbda=1.0)
    step = CPOStep(actor.parameters(), target_kl=target_kl, cg_iters=10, cg_damping=cg_damping)
    optim = torch.optim.Adam([*critic.parameters(), *cost_critic.parameters()], lr=1e-2)
    run = ToyRun()
    for _ in range(iterations):
        batch = loss.estimate_advantages(sample_toy_batch(actor, n_samples, horizon))
        tight = tightener.update(episode_violation_stats(batch, key=("next", UNSAFE_KEY)))
        info = step(loss, batch, c=tight.gap)
        for _ in range(critic_steps):
            out = loss(batch)
            optim.zero_grad()
            (out["loss_critic"] + out["loss_cost_critic"]).backward()
            optim.step()
        rate, ret = _true_metrics(actor)
        run.true_rate.append(rate)
        run.expected_return.append(ret)
        run.margin.append(tight.margin)
        run.case.append(info.case)
        run.accepted.append(info.accepted)
    return run
