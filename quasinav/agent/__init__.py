"""The QuasiNav agent: env assembly, networks, the learner and episode collection."""

from quasinav.agent.collect import collect_episodes
from quasinav.agent.env_factory import BACKENDS, make_env
from quasinav.transforms.agent_inputs import PolicyObservation, QuasimetricInputs
from quasinav.agent.learner import Learner

__all__ = ["collect_episodes", "BACKENDS", "make_env", "PolicyObservation", "QuasimetricInputs", "Learner"]
