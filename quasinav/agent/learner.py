"""The learner: actor, reward and cost critics, the online quasimetric, and one update per iteration.

Algorithms (``algo.name``):

* ``quasinav`` / ``cpo`` -- the actor moves by :class:`~quasinav.safe.CPOStep` on :class:`~quasinav.objectives.CPOLoss`
  with the constraint "per-step violation rate <= delta_v - m_k" (``m_k`` from the tightener); critics by Adam.
* ``ppo_lag`` -- :class:`~quasinav.objectives.PPOLagrangianLoss` (clip PPO on the Lagrangian advantage).
* ``ppo`` -- torchrl's ``ClipPPOLoss``, no constraint.

Whatever the algorithm, ``algo.route`` (Proposition 1 in the loop, :mod:`quasinav.planning.route_field`),
``algo.use_embedding``, ``algo.quasimetric_baseline`` and ``algo.shaping`` decide where the quasimetric
enters (see :mod:`quasinav.agent.networks`); with a route, the baseline and the shaping use the route's
cost-to-go ``route_cost`` instead of the direct ``d(s, g)``. The quasimetric is trained on
``quasimetric.target`` (the step ``energy`` or the scenario ``cost``) times ``quasimetric.cost_scale`` with
:class:`~quasinav.objectives.QuasimetricCostLoss` (or the paper's contrastive loss).
"""

from __future__ import annotations

import time

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.objectives import ClipPPOLoss

from quasinav.transforms.agent_inputs import QM_SCALE
from quasinav.agent.networks import (
    Chain,
    Concat,
    DeterministicAction,
    QuasimetricFeatures,
    QuasimetricModel,
    make_actor,
    make_critic,
)
from quasinav.planning.route_field import RouteGuidance
from quasinav.config.schema import option
from quasinav.objectives import CPOLoss, PPOLagrangianLoss, QuasimetricContrastiveLoss, QuasimetricCostLoss
from quasinav.safe import CPOStep, LagrangeMultiplier, episode_violation_stats, make_tightener
from quasinav.safe.critics import critic_mse

__all__ = ["Learner"]

QM_KEYS = ["qm_state", "action", ("next", "qm_state"), ("next", "qm_cost"), ("next", "action")]


class Learner:
    """Everything that learns, built from the resolved config; ``update(batch, mask)`` is one iteration."""

    def __init__(self, cfg, obs_dim: int, low: torch.Tensor, high: torch.Tensor, scenarios=()):
        a, q = cfg.algo, cfg.quasimetric
        self.algo = option(a.name)
        self.cfg = cfg
        self.route = option(a.route)
        if self.route == "learned" and not (a.use_embedding or a.quasimetric_baseline or a.shaping):
            raise ValueError("algo.route=learned plans with the quasimetric: it needs algo.use_embedding, "
                             "algo.quasimetric_baseline or algo.shaping")
        self.quasimetric = (
            QuasimetricModel(option(q.head), q.dim, q.components, q.hidden)
            if a.use_embedding or a.quasimetric_baseline or a.shaping else None
        )
        # the value d(s, g) that the baseline and the shaping use: Proposition 1's route cost when planning
        self.value_key = "route_cost" if self.route != "none" else "qm_distance"
        in_keys = ["observation"] + (["route_vector"] if self.route != "none" else []) + (
            ["qm_embedding", "qm_distance"] if a.use_embedding else [])
        in_dim = obs_dim + (2 if self.route != "none" else 0) + (q.dim + 1 if a.use_embedding else 0)
        steer = "route_vector" if self.route != "none" else "goal_vector"
        self.actor = make_actor("policy_input", in_dim, low, high, a.hidden, steer if a.pursuit_prior else None)
        self.action_bounds = (low, high)
        self.critic = make_critic("policy_input", in_dim, a.hidden, "state_value",
                                  self.value_key if a.quasimetric_baseline else None)
        constrained = self.algo != "ppo"
        self.cost_critic = make_critic("policy_input", in_dim, a.hidden, "cost_value", None) if constrained else None
        self.features = QuasimetricFeatures(self.quasimetric) if self.quasimetric is not None else None
        self.prepare = TensorDictSequential(*([self.features] if self.features else []),
                                            Concat(in_keys, "policy_input"))
        self.guidance = self._guidance(scenarios) if self.route != "none" else None
        self.policy = self._policy(self.guidance)
        self._make_losses()
        self.critics = [c for c in (self.critic, self.cost_critic) if c is not None]
        self.critic_optim = torch.optim.Adam([p for c in self.critics for p in c.parameters()], lr=a.critic_lr)
        if self.algo in ("ppo", "ppo_lag"):
            self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=a.actor_lr)
        if self.quasimetric is not None:
            # the cost loss's multiplier gets its own, faster group (QRL: 1e-2), as its docstring asks
            dual = [p for n, p in self.qm_loss.named_parameters() if n == "raw_lagrange"]
            primal = [p for n, p in self.qm_loss.named_parameters() if n != "raw_lagrange"]
            groups = [{"params": primal}] + ([{"params": dual, "lr": q.lagrange_lr}] if dual else [])
            self.qm_optim = torch.optim.Adam(groups, lr=q.lr)
            self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(q.buffer_size), batch_size=q.batch_size)

    def _guidance(self, scenarios) -> RouteGuidance:
        if not scenarios:
            raise ValueError(f"algo.route={self.route} needs the scenarios to plan on")
        a = self.cfg.algo
        return RouteGuidance(scenarios, self.route, self.quasimetric, stride=a.route_stride,
                             lookahead=a.route_lookahead, margin_deg=a.route_margin_deg, state_scale=QM_SCALE)

    def _policy(self, guidance: RouteGuidance | None) -> TensorDictSequential:
        return TensorDictSequential(*([guidance] if guidance else []), self.prepare, self.actor)

    def deployment_policy(self, guidance: RouteGuidance | None = None) -> Chain:
        """The deterministic policy as a lean chain (route lookup, quasimetric features, actor mean): what runs
        on the robot, and what ``scripts/bench_train.py`` times. ``guidance`` defaults to the training one."""
        guidance = guidance if guidance is not None else self.guidance
        return Chain(*([guidance] if guidance else []), *self.prepare,
                     DeterministicAction(self.actor, *self.action_bounds))

    def begin_episodes(self, env) -> None:
        """Plan the routes of ``env``'s freshly reset episodes (a no-op without ``algo.route``)."""
        if self.guidance is not None:
            self.guidance.plan(env.map_ids, env.goals)

    def guidance_for(self, scenario) -> RouteGuidance:
        """The route guidance of one env on ``scenario``, planned to its goal."""
        guidance = self._guidance([scenario])
        guidance.plan(torch.zeros(1, dtype=torch.long), torch.tensor([scenario.goal], dtype=torch.float32))
        return guidance

    def policy_for(self, scenario) -> TensorDictSequential:
        """The policy for one held-out episode (one env) on ``scenario``, its route planned to the goal."""
        return self.policy if self.guidance is None else self._policy(self.guidance_for(scenario))

    # ------------------------------------------------------------------ construction
    def _make_losses(self) -> None:
        a, t, q = self.cfg.algo, self.cfg.tightening, self.cfg.quasimetric
        gae = dict(gamma=a.gamma, lmbda=a.gae_lambda)
        if self.algo in ("quasinav", "cpo"):
            self.loss = CPOLoss(self.actor, self.critic, self.cost_critic)
            self.loss.set_keys(cost="unsafe")
            self.cpo_step = CPOStep(self.actor.parameters(), target_kl=a.target_kl)
            kind = option(t.kind)
            kwargs = {"none": {}, "fixed": dict(margin=t.fixed_margin), "ucb": dict(alpha=t.alpha, m_max=t.m_max),
                      "integral": dict(eta=t.eta, m_max=t.m_max),
                      "pi": dict(alpha=t.alpha, eta=t.eta, m_max=t.m_max)}[kind]
            self.tightener = make_tightener(kind, a.cost_limit, **kwargs)
        elif self.algo == "ppo_lag":
            self.multiplier = LagrangeMultiplier(lr=a.lagrangian_lr)
            self.loss = PPOLagrangianLoss(self.actor, self.critic, self.cost_critic, multiplier=self.multiplier,
                                          clip_epsilon=a.clip_epsilon)
            self.loss.set_keys(cost="unsafe", sample_log_prob="action_log_prob")
        else:
            self.loss = ClipPPOLoss(self.actor, self.critic, clip_epsilon=a.clip_epsilon)
            self.loss.set_keys(sample_log_prob="action_log_prob")
        self.loss.make_value_estimator(**gae)
        if self.quasimetric is not None:
            m = self.quasimetric
            if option(q.loss) == "cost":
                self.qm_loss = QuasimetricCostLoss(m.embedding, m.head, offset=q.offset, epsilon=q.epsilon)
            else:
                self.qm_loss = QuasimetricContrastiveLoss(m.embedding, m.head, margin=q.margin, reduction="mean")
            self.qm_loss.set_keys(observation="qm_state", next_observation=("next", "qm_state"))
            if isinstance(self.qm_loss, QuasimetricCostLoss):
                self.qm_loss.set_keys(cost=("next", "qm_cost"))

    # ------------------------------------------------------------------ one iteration
    @torch.no_grad()
    def _prepare(self, batch: TensorDictBase) -> None:
        """Policy inputs at s and s', the quasimetric's step cost, and the potential-based shaping."""
        for td in (batch, batch["next"]):
            if self.guidance is not None:
                self.guidance(td)
            self.prepare(td)
        if self.quasimetric is not None:
            q = self.cfg.quasimetric
            batch["next", "qm_cost"] = batch["next", option(q.target)].float() * q.cost_scale
        if self.cfg.algo.shaping:
            progress = batch[self.value_key] - batch["next", self.value_key]
            batch["next", "env_reward"] = batch["next", "reward"].clone()
            batch["next", "reward"] = batch["next", "reward"] + self.cfg.algo.shaping_weight * progress

    def update(self, batch: TensorDictBase, mask: torch.Tensor) -> dict[str, float]:
        """One learning iteration on the ``[N, T]`` batch of whole episodes (``mask`` marks real steps)."""
        clock = time.perf_counter
        t0 = clock()
        self._prepare(batch)
        with torch.no_grad():
            if hasattr(self.loss, "estimate_advantages"):  # CPO, PPO-Lagrangian: reward and cost GAE
                self.loss.estimate_advantages(batch)
            else:
                self.loss.value_estimator(batch)
        batch["next", "action"] = torch.cat([batch["action"][:, 1:], batch["action"][:, -1:]], dim=1)
        flat = batch[mask]
        t1 = clock()
        metrics = self._cpo_actor(flat) if self.algo in ("quasinav", "cpo") else self._ppo_actor(flat)
        t2 = clock()
        metrics.update(self._critics(flat))
        t3 = clock()
        if self.quasimetric is not None:
            metrics.update(self._quasimetric(flat))
        metrics.update({"time/gae_s": t1 - t0, "time/actor_s": t2 - t1, "time/critics_s": t3 - t2,
                        "time/quasimetric_s": clock() - t3})
        return metrics

    def _cpo_actor(self, flat: TensorDictBase) -> dict[str, float]:
        stats = episode_violation_stats(flat)
        tight = self.tightener.update(stats)
        info = self.cpo_step(self.loss, flat, c=tight.gap)
        out = {f"cpo/{k}": float(v) for k, v in info.to_dict().items()}
        out.update({"safety/margin": tight.margin, "safety/limit": tight.limit, "safety/gap": tight.gap,
                    "safety/violation_rate": stats.rate_mean})
        return out

    def _minibatches(self, flat: TensorDictBase):
        size = min(self.cfg.algo.minibatch_size, flat.shape[0])
        perm = torch.randperm(flat.shape[0])
        for start in range(0, flat.shape[0], size):
            yield flat[perm[start:start + size]]

    def _ppo_actor(self, flat: TensorDictBase) -> dict[str, float]:
        out = {}
        if self.algo == "ppo_lag":
            stats = episode_violation_stats(flat)
            out["safety/lagrange_multiplier"] = self.multiplier.update(stats.rate_mean - self.cfg.algo.cost_limit)
            out["safety/violation_rate"] = stats.rate_mean
        for _ in range(self.cfg.algo.ppo_epochs):
            for mb in self._minibatches(flat):
                losses = self.loss(mb)
                total = losses["loss_objective"] + losses.get("loss_entropy", 0.0)
                self.actor_optim.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.actor.parameters(), 1.0)
                self.actor_optim.step()
        out["ppo/loss_objective"] = losses["loss_objective"].item()
        return out

    def _critics(self, flat: TensorDictBase) -> dict[str, float]:
        for _ in range(self.cfg.algo.critic_epochs):
            for mb in self._minibatches(flat):
                loss_v, ev = critic_mse(mb, self.critic, "state_value", "value_target")
                total = loss_v
                if self.cost_critic is not None:
                    loss_c, cost_ev = critic_mse(mb, self.cost_critic, "cost_value", "cost_value_target")
                    total = total + loss_c
                self.critic_optim.zero_grad()
                total.backward()
                self.critic_optim.step()
        out = {"critic/loss": loss_v.item(), "critic/explained_variance": ev.item()}
        if self.cost_critic is not None:
            out.update({"critic/cost_loss": loss_c.item(), "critic/cost_explained_variance": cost_ev.item()})
        return out

    def _quasimetric(self, flat: TensorDictBase) -> dict[str, float]:
        self.buffer.extend(flat.select(*QM_KEYS).clone())
        for _ in range(self.cfg.quasimetric.updates_per_iter):
            losses = self.qm_loss(self.buffer.sample())
            total = sum(v for k, v in losses.items() if k.startswith("loss_"))
            self.qm_optim.zero_grad()
            total.backward()
            self.qm_optim.step()
        return {f"quasimetric/{k}": v.item() for k, v in losses.items() if v.numel() == 1}

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        state = {"actor": self.actor.state_dict(), "critics": [c.state_dict() for c in self.critics],
                 "critic_optim": self.critic_optim.state_dict()}
        if hasattr(self, "actor_optim"):
            state["actor_optim"] = self.actor_optim.state_dict()
        if hasattr(self, "tightener"):
            state["tightener"] = self.tightener.state_dict()
        if hasattr(self, "multiplier"):
            state["multiplier"] = self.multiplier.state_dict()
        if self.quasimetric is not None:
            # only the written part of the buffer (the rest of a lazy storage is uninitialised memory)
            state.update(qm_loss=self.qm_loss.state_dict(), qm_optim=self.qm_optim.state_dict(),
                         buffer=dict(data=self.buffer.storage[: len(self.buffer)].clone(),
                                     writer=self.buffer.writer.state_dict()))
        return state

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        for critic, critic_state in zip(self.critics, state["critics"], strict=True):
            critic.load_state_dict(critic_state)
        self.critic_optim.load_state_dict(state["critic_optim"])
        if hasattr(self, "actor_optim"):
            self.actor_optim.load_state_dict(state["actor_optim"])
        if hasattr(self, "tightener"):
            self.tightener.load_state_dict(state["tightener"])
        if hasattr(self, "multiplier"):
            self.multiplier.load_state_dict(state["multiplier"])
        if self.quasimetric is not None:
            self.qm_loss.load_state_dict(state["qm_loss"])
            self.qm_optim.load_state_dict(state["qm_optim"])
            self.buffer.extend(state["buffer"]["data"])
            self.buffer.writer.load_state_dict(state["buffer"]["writer"])
