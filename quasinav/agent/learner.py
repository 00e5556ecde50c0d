"""The learner: the agent's networks and its three updates (actor, critics, quasimetric), one iteration at a time.

Built from the ``algo``, ``tightening`` and ``quasimetric`` config nodes; each part reads only its own node:

* the actor update of ``algo.name`` (:mod:`quasinav.agent.algorithms`: CPO for ``quasinav``/``cpo``,
  PPO-Lagrangian, PPO, and the baselines: QRL, TERP-style DDPG, HTRON-style REINFORCE, and the fixed policies
  -- planners followed by pure pursuit, the random floor), owning its loss, step or optimiser and constraint
  machinery, and declaring its actor, reward and what the learner runs for it (``ActorUpdate``'s hooks);
* :class:`~quasinav.agent.critic_update.CriticUpdate` for the reward (and, if constrained, cost) critic;
* :class:`~quasinav.agent.quasimetric_update.QuasimetricUpdate` for the online quasimetric d(s, g).

Whatever the algorithm, ``algo.route`` (Proposition 1 in the loop, :mod:`quasinav.planning.route_field`),
``algo.use_embedding``, ``algo.quasimetric_baseline`` and ``algo.shaping`` decide where the quasimetric enters
(see :mod:`quasinav.agent.networks`); with a route, the baseline and the shaping use the route's cost-to-go
``route_cost`` instead of the direct ``d(s, g)``. The env's ``reward`` is never rewritten: shaping writes
``("next", "shaped_reward")`` and the actor's loss reads it through ``set_keys(reward=...)``.
"""

from __future__ import annotations

import hashlib
import time

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential

from quasinav.agent.algorithms import ALGORITHMS, make_actor_update
from quasinav.agent.collect import collect_episodes
from quasinav.agent.critic_update import CriticUpdate
from quasinav.agent.modules import Chain, Concat
from quasinav.agent.networks import QuasimetricFeatures, QuasimetricModel, make_critic
from quasinav.agent.quasimetric_update import QuasimetricUpdate
from quasinav.envs.sensing import PATCH_KEYS
from quasinav.planning.route_field import RouteGuidance
from quasinav.transforms.agent_inputs import QM_SCALE

__all__ = ["Learner", "SHAPED_REWARD"]

SHAPED_REWARD = "shaped_reward"


def _plain(node) -> DictConfig:
    """A config node with every enum as its name (so the parts compare plain strings)."""
    return OmegaConf.create(OmegaConf.to_container(node, resolve=True, enum_to_str=True))


def _reads_and_writes(modules) -> tuple[list[str], list[str]]:
    """The keys that ``modules``, run in order, read from the TensorDict they are given, and those they write."""
    reads, writes = [], []
    for module in modules:
        reads += [k for k in module.in_keys if k not in writes and k not in reads]
        writes += [k for k in module.out_keys if k not in writes]
    return reads, writes


class Learner:
    """Everything that learns; ``update(batch, mask)`` is one iteration.

    Args:
        algo, tightening, quasimetric: the config nodes of the same names.
        obs_dim: size of the env's ``observation``.
        low, high: the action bounds (2,).
        scenarios: the training maps (needed to plan routes when ``algo.route`` is not ``none``).
    """

    def __init__(self, algo, tightening, quasimetric, obs_dim: int, low: torch.Tensor, high: torch.Tensor,
                 scenarios=()):
        a, q = _plain(algo), _plain(quasimetric)
        self.algo, self.route = a.name, a.route
        if a.name not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {a.name!r}; expected one of {sorted(ALGORITHMS)}")
        algorithm = ALGORITHMS[a.name]
        uses_quasimetric = a.use_embedding or a.quasimetric_baseline or a.shaping or algorithm.needs_quasimetric
        if self.route == "learned" and not uses_quasimetric:
            raise ValueError("algo.route=learned plans with the quasimetric: it needs algo.use_embedding, "
                             "algo.quasimetric_baseline or algo.shaping")
        self.quasimetric = QuasimetricModel.from_config(q) if uses_quasimetric else None
        # the value d(s, g) that the baseline and the shaping use: Proposition 1's route cost when planning
        self.value_key = "route_cost" if self.route != "none" else "qm_distance"
        self.shaping_weight = a.shaping_weight if a.shaping else None
        in_keys = ["observation"] + (["route_vector"] if self.route != "none" else []) + (
            ["qm_embedding", "qm_distance"] if a.use_embedding else [])
        in_dim = obs_dim + (2 if self.route != "none" else 0) + (q.dim + 1 if a.use_embedding else 0)
        steer = "route_vector" if self.route != "none" else "goal_vector"
        if algorithm.own_reward and a.shaping:
            raise ValueError(f"algo.name={a.name} writes its own reward terms: algo.shaping must be false")
        self.actor = algorithm.make_actor("policy_input", in_dim, low, high, a, steer if a.pursuit_prior else None)
        self.action_bounds = (low, high)
        self.critic = make_critic("policy_input", in_dim, a.hidden, "state_value",
                                  self.value_key if a.quasimetric_baseline else None)
        constrained = algorithm.constrained
        self.cost_critic = make_critic("policy_input", in_dim, a.hidden, "cost_value", None) if constrained else None
        self.features = QuasimetricFeatures(self.quasimetric) if self.quasimetric is not None else None
        self.prepare = TensorDictSequential(*([self.features] if self.features else []),
                                            Concat(in_keys, "policy_input"))
        self._route_settings = dict(stride=a.route_stride, lookahead=a.route_lookahead,
                                    margin_deg=a.route_margin_deg, state_scale=QM_SCALE,
                                    interpolate=a.route_interpolate, straighten=a.route_straighten)
        self.guidance = self._guidance(scenarios) if self.route != "none" else None
        self.observation_keys, self.input_keys = _reads_and_writes([*([self.guidance] if self.guidance else []),
                                                                    *self.prepare])
        # the sensing patches kept in the batch: those the inputs read and those the actor reads itself (make_actor)
        self.patch_keys = [key for key in PATCH_KEYS if key in self.observation_keys or key in self.actor.in_keys]
        self.policy = self._policy(self.guidance)
        self.actor_update = make_actor_update(a.name, self.actor, self.critic, self.cost_critic, a, _plain(tightening))
        if self.shaping_weight is not None or algorithm.own_reward:
            self.actor_update.set_keys(reward=SHAPED_REWARD)
        self.learns, self.trains_critics = algorithm.learns, algorithm.trains_critics
        self.critic_update = CriticUpdate(self.critic, self.cost_critic, lr=a.critic_lr, epochs=a.critic_epochs,
                                          minibatch_size=a.minibatch_size)
        self.quasimetric_update = (QuasimetricUpdate.from_config(self.quasimetric, q)
                                   if self.quasimetric is not None else None)

    def _guidance(self, scenarios) -> RouteGuidance:
        if not scenarios:
            raise ValueError(f"algo.route={self.route} needs the scenarios to plan on")
        return RouteGuidance(scenarios, self.route, self.quasimetric, **self._route_settings)

    def _policy(self, guidance: RouteGuidance | None) -> Chain:
        """Route lookup, quasimetric features, ``policy_input`` and the TorchRL actor, as a lean chain."""
        return Chain(*([guidance] if guidance else []), *self.prepare, self.actor)

    def deployment_policy(self, guidance: RouteGuidance | None = None) -> Chain:
        """The deterministic policy as a lean chain (route lookup, quasimetric features, actor mean): what runs
        on the robot, and what ``scripts/bench_train.py`` times. ``guidance`` defaults to the training one."""
        guidance = guidance if guidance is not None else self.guidance
        return Chain(*([guidance] if guidance else []), *self.prepare,
                     self.actor_update.deployment_actor(self.actor, *self.action_bounds))

    def begin_episodes(self, env) -> None:
        """Plan the routes of ``env``'s freshly reset episodes (a no-op without ``algo.route``)."""
        if self.guidance is not None:
            self.guidance.plan(env.map_ids, env.goals)

    def guidance_for(self, scenario) -> RouteGuidance:
        """The route guidance of one env on ``scenario``, planned to its goal."""
        guidance = self._guidance([scenario])
        guidance.plan(torch.zeros(1, dtype=torch.long), torch.tensor([scenario.goal], dtype=torch.float32))
        return guidance

    def policy_for(self, scenario) -> Chain:
        """The policy for one held-out episode (one env) on ``scenario``, its route planned to the goal."""
        return self.policy if self.guidance is None else self._policy(self.guidance_for(scenario))

    def policy_fingerprint(self) -> str:
        """A hash of every parameter the policy acts with (actor and quasimetric): equal iff they act alike."""
        digest = hashlib.sha256()
        for module in (self.actor, self.quasimetric):
            for name, tensor in (module.state_dict().items() if module is not None else ()):
                digest.update(name.encode())
                digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
        return digest.hexdigest()[:16]

    # ------------------------------------------------------------------ one iteration
    def collect(self, env, max_steps: int) -> tuple[TensorDictBase, torch.Tensor]:
        """One iteration's batch and mask (:func:`~quasinav.agent.collect.collect_episodes` of :attr:`policy`,
        routes planned after the reset), without the raw sensing patches that the policy does not read."""
        unread = [key for key in PATCH_KEYS if key not in self.patch_keys]
        return collect_episodes(env, self.policy, max_steps, on_reset=self.begin_episodes, drop=unread)

    def _write_inputs(self, td: TensorDictBase) -> None:
        """The policy's inputs (route, quasimetric features, ``policy_input``) from ``td``'s observations."""
        if self.guidance is not None:
            self.guidance(td)
        self.prepare(td)

    @torch.no_grad()
    def _prepare(self, batch: TensorDictBase, mask: torch.Tensor) -> None:
        """Policy inputs at s and s', the quasimetric's step cost (and segments), and the potential-based shaping.

        The inputs at s are those the policy wrote while collecting (computed only if missing). Where every s'
        is the next step's s (a batch from :meth:`collect`), the inputs at s' are those of s one step later and
        only the last step's are computed; otherwise all are.
        """
        nxt = batch["next"]
        if self.input_keys[-1] not in batch.keys():
            self._write_inputs(batch)
        if all(torch.equal(nxt[key][:, :-1], batch[key][:, 1:]) for key in self.observation_keys):
            last = nxt[:, -1]
            self._write_inputs(last)
            for key in self.input_keys:
                nxt.set(key, torch.cat([batch[key][:, 1:], last[key].unsqueeze(1)], dim=1))
        else:
            self._write_inputs(nxt)
        if self.quasimetric_update is not None:
            if self.quasimetric_update.needs_segments:
                self.quasimetric_update.write_segments(batch, mask)
            self.quasimetric_update.write_step_cost(batch)
        if self.shaping_weight is not None:
            progress = batch[self.value_key] - batch["next", self.value_key]
            batch["next", SHAPED_REWARD] = batch["next", "reward"] + self.shaping_weight * progress
        self.actor_update.write_reward(batch)

    def update(self, batch: TensorDictBase, mask: torch.Tensor) -> dict[str, float]:
        """One learning iteration on the ``[N, T]`` batch of whole episodes (``mask`` marks real steps), as
        :meth:`collect` returns them (nothing to do for an algorithm that does not learn)."""
        if not self.learns:
            return {}
        clock = time.perf_counter
        t0 = clock()
        self._prepare(batch, mask)
        with torch.no_grad():
            self.actor_update.estimate_advantages(batch)
        batch["next", "action"] = torch.cat([batch["action"][:, 1:], batch["action"][:, -1:]], dim=1)
        flat = batch[mask]
        t1 = clock()
        metrics = self.actor_update.step(flat)
        t2 = clock()
        if self.trains_critics:
            metrics.update(self.critic_update.step(flat))
        t3 = clock()
        if self.quasimetric_update is not None:
            metrics.update(self.quasimetric_update.step(flat))
        metrics.update({"time/gae_s": t1 - t0, "time/actor_s": t2 - t1, "time/critics_s": t3 - t2,
                        "time/quasimetric_s": clock() - t3})
        return metrics

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        state = {"actor": self.actor.state_dict(), "actor_update": self.actor_update.state_dict(),
                 "critics": self.critic_update.state_dict()}
        if self.quasimetric_update is not None:
            state["quasimetric"] = self.quasimetric_update.state_dict()
        return state

    def load_state_dict(self, state: dict) -> None:
        expected = {"actor", "actor_update", "critics"} | ({"quasimetric"} if self.quasimetric_update else set())
        if set(state) != expected:
            raise ValueError(f"learner state has keys {sorted(state)}, expected {sorted(expected)}")
        self.actor.load_state_dict(state["actor"])
        self.actor_update.load_state_dict(state["actor_update"])
        self.critic_update.load_state_dict(state["critics"])
        if self.quasimetric_update is not None:
            self.quasimetric_update.load_state_dict(state["quasimetric"])
