"""The algorithms by name: the registry from which the ``algo.name`` choices are derived.

Each module of this package defines one :class:`~quasinav.agent.algorithms.base.ActorUpdate` and registers it
with :func:`register_algorithm`; every module here is imported below, so adding an algorithm is one new module
plus ``conf/algo/<name>.yaml``, with no string branch anywhere else.

Example:
    >>> sorted(ALGORITHMS)
    ['cpo', 'ganav_style', 'htron_style', 'ppo', 'ppo_lag', 'pursuit', 'qrl', 'quasinav', 'random', 'terp_style']
    >>> ALGORITHMS["quasinav"].__name__, ALGORITHMS["ppo"].constrained
    ('CPOActorUpdate', False)
"""

from __future__ import annotations

import importlib
import pkgutil

from quasinav.agent.algorithms.base import ActorUpdate

__all__ = ["ALGORITHMS", "ActorUpdate", "register_algorithm", "make_actor_update"]

ALGORITHMS: dict[str, type[ActorUpdate]] = {}


def register_algorithm(*names: str):
    """Class decorator: make an :class:`ActorUpdate` available as ``algo.name=<name>`` for each name."""
    def register(cls: type[ActorUpdate]) -> type[ActorUpdate]:
        for name in names:
            if name in ALGORITHMS:
                raise ValueError(f"algorithm {name!r} is registered twice ({ALGORITHMS[name].__name__}, {cls.__name__})")
            ALGORITHMS[name] = cls
        return cls
    return register


def make_actor_update(name: str, actor, critic, cost_critic, algo, tightening) -> ActorUpdate:
    """The actor update of algorithm ``name`` built from the ``algo`` and ``tightening`` config nodes."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; expected one of {sorted(ALGORITHMS)}")
    return ALGORITHMS[name].from_config(actor, critic, cost_critic, algo, tightening)


for _module in pkgutil.iter_modules(__path__):
    if _module.name != "base":
        importlib.import_module(f"{__name__}.{_module.name}")
