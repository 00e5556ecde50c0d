"""Settings of the terrain-navigation envs, and the routing of ``**settings`` keyword overrides.

Example:
    >>> (s,) = split_overrides({"max_steps": 50}, EnvSettings)
    >>> s.max_steps
    50
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["EnvSettings", "split_overrides"]


@dataclass(frozen=True)
class EnvSettings:
    """Backend-agnostic settings of :class:`~quasinav.envs.base.TerrainNavEnv`.

    Reward: ``reward = paper_reward + progress_weight * (d_prev - d) + goal_bonus * success
    - failure_penalty * failure``, with ``d`` the horizontal distance to the goal. The paper's rewards alone
    give no incentive to reach the goal (hill scenario), hence the goal terms; set all three to 0 for the
    pure paper reward, which is also written to ``paper_reward``. The bonus must outweigh the climbing the
    route needs: the hill reward charges ``alpha_hill * kappa_up`` = 10 per metre climbed, so with a bonus
    of 10 a policy that stays put scores higher than one that reaches a goal 2 m up (measured: CPO learned
    exactly that); 50 makes reaching the goal the better return.
    """

    control_dt: float = 0.1  # s per agent step (10 Hz)
    max_steps: int = 600  # agent steps before truncation
    patch_size: int = 16  # egocentric patch side, in samples
    patch_resolution: float | None = None  # m between patch samples; None: the map's resolution
    history: int = 5  # headings / strides kept for the curvature feature
    goal_bonus: float = 50.0
    progress_weight: float = 1.0  # reward per metre of progress towards the goal
    failure_penalty: float = 10.0
    random_start_goal: bool = False  # False: the scenario's start and goal; True: Scenario.sample_start_goal
    min_start_goal_distance: float = 15.0  # m, with random_start_goal
    start_yaw_noise: float = 0.0  # rad, uniform +- around the start->goal heading
    edge_margin: float | None = None  # m; leaving the map shrunk by it fails (None: the scenario's margin)
    v_min: float = -1.0  # m/s; the action's lower speed bound (reverse allowed by default)

    def __post_init__(self):
        checks = {
            "control_dt": self.control_dt > 0,
            "max_steps": self.max_steps >= 1,
            "patch_size": self.patch_size >= 3,
            "patch_resolution": self.patch_resolution is None or self.patch_resolution > 0,
            "history": self.history >= 2,
            "min_start_goal_distance": self.min_start_goal_distance >= 0,
            "start_yaw_noise": self.start_yaw_noise >= 0,
            "edge_margin": self.edge_margin is None or self.edge_margin >= 0,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"invalid env setting {name}={getattr(self, name)!r}")


def split_overrides(overrides: dict, *classes):
    """Build one instance of each settings dataclass from ``overrides`` (routed by field name).

    Returns the instances in order; an override no class knows raises ValueError naming it.
    """
    remaining = dict(overrides)
    out = []
    for cls in classes:
        names = {f.name for f in fields(cls)}
        out.append(cls(**{k: remaining.pop(k) for k in list(remaining) if k in names}))
    if remaining:
        known = sorted(f.name for cls in classes for f in fields(cls))
        raise ValueError(f"unknown env setting(s) {sorted(remaining)}; expected some of {known}")
    return tuple(out)
