"""Transforms that assemble the agent's inputs from the env's observations.

* :class:`PolicyObservation` -- ``observation`` = [terrain features f(s), body velocity, attitude], the
  input of actor and critics (the paper's f(s) plus proprioception).
* :class:`QuasimetricInputs` -- ``qm_state`` of the robot and ``qm_goal`` of the goal (recovered from the
  body-frame goal vector): the arguments of d(s, g), computed by
  :class:`~quasinav.transforms.quasimetric_state.QuasimetricState` (position only, or position and the
  terrain read from the map there; that module says which of it the robot senses and which is a privilege).

Both work on a live env (after steps and resets) and on replay-buffer samples, except
``QuasimetricInputs(inputs="terrain")``, which reads each env's map from its env and so works on the env only.
"""

from __future__ import annotations

import torch
from torchrl.data import Unbounded
from torchrl.envs import CatTensors, Transform

from quasinav.transforms.quasimetric_state import QM_SCALE, QuasimetricState

__all__ = ["PolicyObservation", "QuasimetricInputs", "POLICY_PARTS", "QM_SCALE"]

POLICY_PARTS = ("terrain_features", "velocity", "attitude")


def PolicyObservation(out_key: str = "observation") -> CatTensors:  # noqa: N802 - a transform factory
    """Concatenate :data:`POLICY_PARTS` into ``out_key`` (keeping the parts)."""
    return CatTensors(in_keys=list(POLICY_PARTS), out_key=out_key, del_keys=False, sort=False)


class QuasimetricInputs(Transform):
    """Write ``qm_state`` and ``qm_goal`` from ``pose`` and ``goal_vector``: world (x, y, z) / ``scale`` and, with
    ``inputs="terrain"``, the terrain of the ``scenarios`` there (the env's maps; each env's map is read from
    the parent env's ``map_ids``, so that mode works on the env only, not on stored TensorDicts).

    Example:
        >>> from tensordict import TensorDict
        >>> td = TensorDict({"pose": torch.tensor([[1.0, 2.0, 0.5, 1.5707963]]),
        ...                  "goal_vector": torch.tensor([[3.0, 0.0, 1.0]])}, [1])
        >>> QuasimetricInputs(scale=1.0)(td)["qm_goal"].round(decimals=4)
        tensor([[1.0000, 5.0000, 1.5000]])
    """

    def __init__(self, scale: float = QM_SCALE, inputs: str = "position", scenarios=()):
        super().__init__(in_keys=["pose", "goal_vector"], out_keys=["qm_state", "qm_goal"])
        self.state = QuasimetricState(scenarios, inputs, scale)

    def _map_ids(self) -> torch.Tensor | None:
        if self.state.inputs == "position":
            return None
        parent = self.parent
        if parent is None:
            raise RuntimeError("QuasimetricInputs(inputs='terrain') reads each env's map from its env: use it in one")
        return parent.base_env.map_ids

    def _call(self, tensordict):
        pose, goal = tensordict.get("pose"), tensordict.get("goal_vector")
        yaw = pose[..., 3]
        c, s = torch.cos(yaw), torch.sin(yaw)
        gx = pose[..., 0] + c * goal[..., 0] - s * goal[..., 1]
        gy = pose[..., 1] + s * goal[..., 0] + c * goal[..., 1]
        gz = pose[..., 2] + goal[..., 2]
        ids = self._map_ids()
        tensordict.set("qm_state", self.state(pose[..., :3], ids))
        tensordict.set("qm_goal", self.state(torch.stack([gx, gy, gz], dim=-1), ids))
        return tensordict

    forward = _call

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        shape = observation_spec["pose"].shape[:-1] + (self.state.size,)
        for key in self.out_keys:
            observation_spec[key] = Unbounded(shape=shape, dtype=torch.float32, device=observation_spec.device)
        return observation_spec
