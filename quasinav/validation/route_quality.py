"""The offline route-quality check of a learned quasimetric: explore in the twin, train, plan on held-out maps.

No RL in the loop. :func:`explore` drives the twin on the training maps with :class:`ExplorationPolicy`;
:func:`training_batch` turns the rollout into ``qm_state`` transitions and short segments of it;
:func:`train_variant` trains one :class:`Variant` (inputs, frame, head, loss) with the project's
:class:`~quasinav.agent.quasimetric_update.QuasimetricUpdate`; :func:`route_quality` prices the routes its edge
weights give on a map the model never saw, on the graph the agent plans on
(:class:`~quasinav.planning.route_field.RouteGuidance`), with the exact edge energies the oracle uses.

Example:
    >>> from quasinav.terrain import make_scenario
    >>> maps = [make_scenario("hill", seed=k, size=48, start_goal_offset=3.0) for k in range(2)]
    >>> batch = training_batch(explore(maps, num_envs=4, steps=30), maps, "terrain", max_segment=8)
    >>> batch["qm_state"].shape, batch["future", "qm_state"].shape
    (torch.Size([120, 14]), torch.Size([120, 14]))
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch
from scipy import stats
from scipy.sparse import csgraph
from tensordict import TensorDict, TensorDictBase

from quasinav.agent.networks import QuasimetricModel
from quasinav.agent.quasimetric_update import QuasimetricUpdate
from quasinav.agent.segments import episode_ids, future_segments
from quasinav.costs import EnergyConfig
from quasinav.envs import TwinTerrainEnv
from quasinav.objectives.quasimetric_cost import cost_loss_calibration
from quasinav.planning.route_field import RouteGuidance
from quasinav.terrain import SOIL_NAMES, Scenario, ScenarioParams, TerrainMap, make_scenario
from quasinav.transforms.quasimetric_state import QuasimetricState

__all__ = ["ExplorationPolicy", "explore", "training_batch", "Variant", "VARIANTS", "TrainedVariant", "train_variant",
           "route_quality", "SHIFTS", "shifted", "cost_per_metre_by_heading"]


class ExplorationPolicy:
    """Straight runs at the planner's ``speed``, broken by turns in place of random length and direction.

    With random start headings (the env's ``start_yaw_noise = pi``) this drives every heading over every soil
    and grain, at the speed the oracle's edge energies assume, so the step energies price the same motion as
    the graph's edges (a step while turning also pays the turning power). Writes ``action`` and ``map_id``
    (each env's map, read from ``env``).
    """

    def __init__(self, env: TwinTerrainEnv, speed: float | None = None, *, turn_rate: float = 1.0,
                 turn_probability: float = 0.02, turn_steps: tuple[int, int] = (3, 15), seed: int = 0):
        if not 0 <= turn_probability <= 1:
            raise ValueError(f"turn_probability must lie in [0, 1], got {turn_probability}")
        self.env, self.speed = env, EnergyConfig().nominal_speed if speed is None else speed
        self.turn_rate, self.turn_probability, self.turn_steps = turn_rate, turn_probability, turn_steps
        self.generator = torch.Generator().manual_seed(seed)
        n = env.batch_size[0]
        self.turn_left = torch.zeros(n, dtype=torch.long)  # steps of the current turn still to go
        self.turn_sign = torch.ones(n)

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        n, g = self.turn_left.shape[0], self.generator
        start = (torch.rand(n, generator=g) < self.turn_probability) & (self.turn_left == 0)
        self.turn_left[start] = torch.randint(*self.turn_steps, (n,), generator=g)[start]
        self.turn_sign[start] = torch.where(torch.rand(n, generator=g) < 0.5, -1.0, 1.0)[start]
        turning = self.turn_left > 0
        action = torch.stack([torch.where(turning, 0.0, self.speed), turning * self.turn_sign * self.turn_rate], -1)
        self.turn_left = (self.turn_left - 1).clamp(min=0)
        td.set("action", action.to(self.env.device))
        td.set("map_id", self.env.map_ids)
        return td


@torch.no_grad()
def explore(scenarios, *, num_envs: int = 64, steps: int = 1500, seed: int = 0) -> TensorDictBase:
    """``[N, T]`` twin rollout of :class:`ExplorationPolicy` on ``scenarios``; every episode (random start,
    random heading) ends at the map's margin, a failure or the time limit and the env then starts a new one."""
    env = TwinTerrainEnv(list(scenarios), num_envs, seed, random_start_goal=True,
                         start_yaw_noise=math.pi, min_start_goal_distance=0.0, v_min=0.0, max_steps=600)
    try:
        return env.rollout(steps, ExplorationPolicy(env, seed=seed), break_when_any_done=False)
    finally:
        env.close()


def training_batch(rollout: TensorDictBase, scenarios, inputs: str, *, max_segment: int = 16,
                   seed: int = 0) -> TensorDictBase:
    """Flat transitions of an :func:`explore` rollout with their ``qm_state`` and a segment of each.

    Keys: ``qm_state``, ``action``, ``("next", k)`` for ``qm_state``, ``energy``, ``cost``, ``action`` (the
    action taken there), ``("future", k)`` for ``qm_state``, ``energy``, ``cost`` at ``t + k`` and summed over
    the steps ``t .. t + k - 1`` (and ``steps``, that ``k``: uniform in ``1 .. max_segment``, cut at the
    episode's end), and
    ``step_length`` (m). ``qm_state`` is :class:`QuasimetricState` of ``inputs`` on ``scenarios``.
    """
    n, t = rollout.batch_size
    state = QuasimetricState(scenarios, inputs)
    maps = rollout["map_id"]
    position, next_position = rollout["pose"][..., :3], rollout["next", "pose"][..., :3]
    episode = episode_ids(rollout["next", "done"].reshape(n, t))
    following = (torch.arange(t).expand(n, t) + 1).clamp(max=t - 1)
    next_action = torch.where((episode.gather(1, following) == episode)[..., None],
                              rollout["action"].gather(1, following[..., None].expand(n, t, 2)), rollout["action"])
    future = future_segments(next_position, {key: rollout["next", key] for key in ("energy", "cost")}, episode,
                             max_segment=max_segment, generator=torch.Generator().manual_seed(seed))
    future["qm_state"] = state(future["qm_state"], maps)
    batch = TensorDict({
        "qm_state": state(position, maps), "action": rollout["action"],
        "next": {"qm_state": state(next_position, maps), "energy": rollout["next", "energy"],
                 "cost": rollout["next", "cost"], "action": next_action},
        "future": future, "step_length": (next_position[..., :2] - position[..., :2]).norm(dim=-1),
    }, batch_size=[n, t])
    return batch.reshape(-1)


@dataclass(frozen=True)
class Variant:
    """One way to learn d: what ``qm_state`` holds, the frame pairs are compared in, the head and the loss."""

    name: str
    inputs: str = "terrain"
    frame: str = "world"
    head: str = "iqe"
    loss: str = "cost"


VARIANTS = (
    Variant("position-only QRL", inputs="position"),  # today's qm_state
    Variant("terrain QRL"),  # the default pairing (IQE + cost-grounded loss) on the terrain state
    Variant("terrain, paper's d_H + contrastive", head="asym_norm", loss="contrastive"),
    Variant("terrain, segment fit", loss="segment"),  # the loss of the last row, in the world frame
    Variant("terrain, local frame, segment fit", frame="local", loss="segment"),
)


@dataclass
class TrainedVariant:
    """A trained :class:`Variant`: its model, its loss's cost scale (units per J; ``None`` if d has no cost
    units, as with the contrastive loss) and its last training diagnostics (with the ``calibration/...`` of
    :func:`cost_loss_calibration` it trained with)."""

    variant: Variant
    model: QuasimetricModel
    cost_scale: float | None
    diagnostics: dict


def train_variant(variant: Variant, rollout: TensorDictBase, scenarios, *, updates: int = 2000,
                  batch_size: int = 256, seed: int = 0, dim: int = 64, components: int = 8,
                  hidden: int = 128) -> TrainedVariant:
    """Train ``variant`` on an :func:`explore` rollout of ``scenarios`` to learn the step energy.

    The cost loss is calibrated from the rollout's statistics (:func:`cost_loss_calibration`: a typical step
    costs 1, random pairs' straight-line costs set the offset) and uses its multi-step constraint on the
    segments of :func:`training_batch`; the segment loss fits those segments; the contrastive loss is the
    paper's (margin 1, mean reduction).
    """
    torch.manual_seed(seed)
    batch = training_batch(rollout, scenarios, variant.inputs, seed=seed)
    model = QuasimetricModel(variant.head, dim, components, hidden, variant.inputs, frame=variant.frame)
    position = rollout["pose"][..., :2].reshape(-1, 2)
    others = torch.randperm(position.shape[0], generator=torch.Generator().manual_seed(seed))
    cal = cost_loss_calibration(batch["next", "energy"].reshape(-1), batch["step_length"],
                                (position - position[others]).norm(dim=-1))
    update = QuasimetricUpdate(model, loss=variant.loss, target="energy", cost_scale=cal["cost_scale"], lr=1e-3,
                               lagrange_lr=1e-2, updates=updates, batch_size=batch_size, buffer_size=batch.shape[0],
                               offset=cal["offset"], epsilon=cal["epsilon"], margin=1.0,
                               init_lagrange=cal["init_lagrange"], multistep=True)
    update.write_step_cost(batch)
    diagnostics = update.step(batch) | {f"calibration/{key}": value for key, value in cal.items()}
    return TrainedVariant(variant, model, None if variant.loss == "contrastive" else cal["cost_scale"], diagnostics)


def _route_energy(energy, predecessors: np.ndarray, start: int, goal: int) -> float:
    """Exact energy (J) of the route ``predecessors`` gives from ``start`` to ``goal``, summed edge by edge."""
    total, node = 0.0, goal
    while node != start:
        previous = predecessors[node]
        total += energy[previous, node]
        node = previous
    return total


@torch.no_grad()
def route_quality(trained: TrainedVariant, scenario: Scenario, *, pairs: int, seed: int, stride: int = 2,
                  margin_deg: float = 5.0, min_distance: float = 15.0) -> dict[str, np.ndarray]:
    """Route quality of ``trained`` on one map, on the safe graph the agent plans on.

    Returns ``spearman`` (1,): of the learned edge weights with the exact edge energies over every edge; and per
    start/goal pair (``scenario.sample_start_goal`` with ``default_rng([seed, 1])``, at least ``min_distance`` m
    apart; pairs the graph cannot connect, or that the map has no room for, are skipped) the energy of the
    learned route (``learned``) and of the shortest route (``length``)
    over the grid-optimal energy on that graph, ``oracle`` the same of the energy-weighted route (1 up to
    rounding: a check of the route extraction), and ``direct``: d(start, goal) in J over it (NaN without cost
    units).
    """
    guide = RouteGuidance([scenario], "learned", trained.model, stride=stride, margin_deg=margin_deg)
    g = guide.graphs[0]
    learned = guide.edge_weights(0)
    energy, by_learned, by_length = g.matrix(g.energy), g.matrix(learned), g.matrix(g.lengths)
    leaves = np.bincount(g.src, minlength=g.n) > 0
    rng = np.random.default_rng([seed, 1])
    out = {"learned": [], "length": [], "oracle": [], "direct": []}
    for _ in range(pairs):
        try:
            start_xy, goal_xy = scenario.sample_start_goal(rng, min_distance)
        except RuntimeError:  # no free pair left (a shifted map can be unsafe almost everywhere)
            break
        start = int(np.argmin(np.where(leaves, np.linalg.norm(g.xy - start_xy, axis=-1), np.inf)))
        goal = int(np.argmin(np.where(g.entered, np.linalg.norm(g.xy - goal_xy, axis=-1), np.inf)))
        optimal = csgraph.dijkstra(energy, indices=start)[goal]
        if not np.isfinite(optimal) or start == goal:
            continue
        for key, weights in (("learned", by_learned), ("length", by_length), ("oracle", energy)):
            _, predecessors = csgraph.dijkstra(weights, indices=start, return_predecessors=True)
            out[key].append(_route_energy(energy, predecessors, start, goal) / optimal)
        d = float(trained.model.distance(g.states[start], g.states[goal]))
        out["direct"].append(d / trained.cost_scale / optimal if trained.cost_scale else math.nan)
    out = {key: np.array(values) for key, values in out.items()}
    out["spearman"] = np.array([stats.spearmanr(learned, g.energy).statistic])
    return out


def _reshuffle_soils(scenario: Scenario) -> Scenario:
    """Every soil patch relabelled (asphalt -> sand, gravel -> mud, grass -> asphalt, sand -> gravel,
    mud -> grass): the undulating scenario's mud patch on the direct route becomes grass, its sand gravel."""
    t = scenario.terrain
    relabel = np.array([3, 4, 0, 1, 2], dtype=np.uint8)
    terrain = TerrainMap(t.heights, relabel[t.classes], t.resolution, t.origin, t.obstacles)
    return dataclasses.replace(scenario, terrain=terrain)


def _rotate_grain(scenario: Scenario) -> Scenario:
    """The grain turned by +90 deg: the band's easy direction points south and the rest's north, directions no
    training map has (there the grain runs east or west)."""
    return dataclasses.replace(scenario, grain=(scenario.grain + math.pi / 2).astype(np.float32))


SHIFTS = {  # scenario name -> the distribution shift of :func:`shifted`
    "undulating": "soil patches reshuffled",
    "hill": "hill twice as high",
    "directional": "grain rotated by 90 deg",
}


def shifted(name: str, seed: int, **params) -> Scenario:
    """Map ``seed`` of scenario ``name`` (``params``: make_scenario overrides) under its shift (:data:`SHIFTS`)."""
    if name == "hill":
        return make_scenario(name, seed, **{**params, "hill_height": 2 * params.get("hill_height",
                                                                                     ScenarioParams.hill_height)})
    if name == "undulating":
        return _reshuffle_soils(make_scenario(name, seed, **params))
    if name == "directional":
        return _rotate_grain(make_scenario(name, seed, **params))
    raise ValueError(f"no distribution shift for scenario {name!r}; expected one of {sorted(SHIFTS)}")


@torch.no_grad()
def cost_per_metre_by_heading(trained: TrainedVariant, scenario: Scenario, *, stride: int = 2,
                              margin_deg: float = 5.0) -> dict[tuple[str, str], tuple[float, float]]:
    """Mean true and learned cost per metre (J/m) of the route graph's straight east- and westbound edges, per
    soil of their first node: ``{(soil, "east" | "west"): (true, learned)}``; the learned weights are scaled to
    the true total over the graph (routes depend on their ratios only)."""
    guide = RouteGuidance([scenario], "learned", trained.model, stride=stride, margin_deg=margin_deg)
    g = guide.graphs[0]
    learned = guide.edge_weights(0)
    learned = learned * g.energy.sum() / learned.sum()
    step = g.xy[g.dst] - g.xy[g.src]
    straight = np.isclose(np.abs(step[:, 0]), g.lengths) & (g.lengths > 0)
    soil = scenario.terrain.sample(scenario.terrain.classes, g.xy[g.src, 0], g.xy[g.src, 1])
    out = {}
    for k in np.unique(soil):
        for direction, sign in (("east", 1.0), ("west", -1.0)):
            edges = straight & (soil == k) & (np.sign(step[:, 0]) == sign)
            if edges.any():
                out[SOIL_NAMES[k], direction] = (float(np.mean(g.energy[edges] / g.lengths[edges])),
                                                 float(np.mean(learned[edges] / g.lengths[edges])))
    return out
