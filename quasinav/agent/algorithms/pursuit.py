"""Fixed planner + pure-pursuit controllers: the GANav-inspired baseline and the reference rows. Nothing learns.

The actor is the shared residual actor of :func:`~quasinav.agent.networks.make_actor` with its residual set to
zero, so its deterministic action is the pure-pursuit command towards the steering point
(:class:`~quasinav.agent.networks.PursuitPrior`; the prior, as every learner's, is clamped to 95% of the action
range, so the turn rate saturates at 0.95 of its bound): the route's look-ahead point with ``algo.route`` set, the
goal itself without one. Which planner drives it is ``algo.route``:

=================================  ===============  =====================================================
row                                ``algo.route``   what it reads
=================================  ===============  =====================================================
``ganav_style`` (GANav-inspired)   ``class_cost``   map, the map's true soil classes (perfect segmentation)
``pursuit`` oracle + pursuit       ``oracle``       map, soils and the true energy model (the limit)
``pursuit`` shortest safe path     ``distance``     map (elevation and obstacles only)
``pursuit`` straight line          ``none``         the goal's position only
=================================  ===============  =====================================================

Training runs no iterations for these (``learns = False``); ``quasinav-train`` goes straight to the held-out
evaluation, so every row is evaluated by the same code on the same episodes as the learning methods.
"""

from __future__ import annotations

import torch

from quasinav.agent.algorithms import register_algorithm
from quasinav.agent.algorithms.base import FixedPolicy

__all__ = ["PursuitFollower"]


@register_algorithm("ganav_style", "pursuit")
class PursuitFollower(FixedPolicy):
    """Pure pursuit along ``algo.route``: the residual actor with a zero residual, never updated.
    ``ganav_style`` plans on the class-cost map only (an ablation that changes ``algo.route`` is refused)."""

    @classmethod
    def make_actor(cls, in_key, in_dim, low, high, algo, prior_key):
        if algo.name == "ganav_style" and algo.route != "class_cost":
            raise ValueError(f"algo.name=ganav_style plans on the class-cost map: algo.route must be class_cost, "
                             f"got {algo.route!r} (an ablation or override changed it)")
        if prior_key is None:
            raise ValueError(f"algo.name={algo.name} follows its route by pure pursuit: algo.pursuit_prior must "
                             f"be true")
        actor = super().make_actor(in_key, in_dim, low, high, algo, prior_key)
        last = actor.module[0].module.net[-1]  # the residual MLP's output layer: loc and scale
        with torch.no_grad():
            last.weight.zero_()
            last.bias.zero_()
        return actor
