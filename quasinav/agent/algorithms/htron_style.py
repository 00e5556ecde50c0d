"""HTRON-style heavy-tailed REINFORCE on a sparse reward (a re-implementation; not the authors' code).

HTRON (Weerakoon, Chakraborty, Karapetyan, Sathyamoorthy, Bedi, Manocha, "HTRON: Efficient Outdoor Navigation
with Sparse Rewards via Heavy Tailed Adaptive Reinforce Algorithm", CoRL 2022) has no public code. What is
re-implemented here is what the method is described as: a Monte-Carlo policy gradient (REINFORCE) with a
heavy-tailed policy, an adaptive step size and a sparse reward. What the paper does not give us is chosen and
named here (and in ``conf/algo/htron_style.yaml``):

* policy -- :class:`~quasinav.agent.distributions.TanhStudentT`, a Student-t with ``algo.student_t_df``
  degrees of freedom (default 1: Cauchy; 2 is offered) pushed through tanh onto the action box (censored at
  the bounds so the log-probability of every stored action is exact), on the same network as the other
  baselines: a residual on the pure-pursuit prior towards the goal (``algo.pursuit_prior: true``, as for PPO),
  so the heavy tails explore around the pursuit command; the deterministic action is ``tanh(loc)`` mapped,
  exactly :class:`~quasinav.agent.modules.DeterministicAction`'s, so evaluation is unchanged;
* reward -- sparse, written to ``("next", "shaped_reward")``: +1 when s' is the goal (``success``), -1 when
  the episode ends otherwise (a failure: off-map, flip, tip, roll, stuck, *and* the time limit -- a timeout
  did not reach the goal; scoring it 0 would make standing still beat trying), 0 on every other step;
* update -- :class:`~quasinav.objectives.ReinforceLoss` on the discounted Monte-Carlo return
  (``algo.gamma``) minus the batch-mean return (a variance-reduction baseline; whether HTRON uses one is not
  known here), ``algo.reinforce_steps`` Adam steps (the adaptive step size; lr ``algo.actor_lr``) per
  iteration on the whole batch, each with the gradient norm clipped at ``algo.reinforce_max_grad_norm``.

No critic is trained (``trains_critics = False``) and there is no constraint (``constrained = False``,
``tightening`` must be ``none``). Privileges: none beyond PPO's -- the policy reads the shared ``observation``
(terrain features of the onboard patch, proprioception) and the goal vector (for the pursuit prior); the
reward reads only the env's ``success`` and ``done`` flags. No global map, soil classes or energy model.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import ActorUpdate, require_no_tightening
from quasinav.agent.distributions import TanhStudentT
from quasinav.agent.networks import policy_distribution
from quasinav.objectives import ReinforceLoss

__all__ = ["HTRONActorUpdate", "SPARSE_REWARD_KEY", "sparse_reward"]

SPARSE_REWARD_KEY = "shaped_reward"  # the learner's SHAPED_REWARD: an algorithm's own reward, never the env's


def sparse_reward(success: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
    """+1 where s' is the goal, -1 where the episode ends without it (failure or time limit), else 0."""
    success, done = success.bool(), done.bool()
    return success.float() - (done & ~success).float()


@register_algorithm("htron_style")
class HTRONActorUpdate(ActorUpdate):
    """REINFORCE with Adam on the heavy-tailed actor and the sparse reward (see the module docstring)."""

    constrained = False
    trains_critics = False
    own_reward = True

    def __init__(self, loss: ReinforceLoss, actor, *, lr: float, steps: int, max_grad_norm: float):
        super().__init__(loss)
        self.actor, self.steps, self.max_grad_norm = actor, steps, max_grad_norm
        self.optim = torch.optim.Adam(actor.parameters(), lr=lr)

    @classmethod
    def make_actor(cls, in_key, in_dim, low, high, algo, prior_key):
        # the shared network (MLP, as a residual on the pursuit prior if prior_key) writing loc and scale
        shared = super().make_actor(in_key, in_dim, low, high, algo, prior_key)
        return policy_distribution(shared.module[0], low, high, TanhStudentT, df=float(algo.student_t_df))

    @classmethod
    def from_config(cls, actor, critic, cost_critic, algo, tightening) -> HTRONActorUpdate:
        require_no_tightening(algo.name, tightening)
        loss = ReinforceLoss(actor, baseline="batch_mean")
        loss.set_keys(sample_log_prob="action_log_prob")
        loss.make_value_estimator(gamma=algo.gamma)
        return cls(loss, actor, lr=algo.actor_lr, steps=algo.reinforce_steps,
                   max_grad_norm=algo.reinforce_max_grad_norm)

    def write_reward(self, batch: TensorDictBase) -> None:
        nxt = batch["next"]
        nxt.set(SPARSE_REWARD_KEY, sparse_reward(nxt["success"], nxt["done"]))

    def step(self, flat: TensorDictBase) -> dict[str, float]:
        for _ in range(self.steps):
            out = self.loss(flat)
            self.optim.zero_grad()
            out["loss_objective"].backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            self.optim.step()
        return {"reinforce/loss_objective": out["loss_objective"].item(),
                "reinforce/mean_return": out["mean_return"].item(),
                "reinforce/kl_approx": out["kl_approx"].item(), "reinforce/grad_norm": grad_norm.item()}

    def state_dict(self) -> dict:
        return {"optim": self.optim.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.optim.load_state_dict(state["optim"])
