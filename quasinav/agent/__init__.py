"""The QuasiNav agent: env assembly, networks, the learner's parts (:mod:`~quasinav.agent.algorithms`, critic and
quasimetric updates), episode collection and the lean deployment modules."""

from quasinav.agent.collect import collect_episodes
from quasinav.agent.env_factory import BACKENDS, env_settings, make_env
from quasinav.agent.learner import Learner

__all__ = ["collect_episodes", "BACKENDS", "env_settings", "make_env", "Learner"]
