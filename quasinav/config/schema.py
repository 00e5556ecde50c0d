"""Dataclass schemas of the Hydra configs, registered in Hydra's ConfigStore.

Composition checks names and types: a typo'd key, an unknown group option or an unknown enum value
(scenario, backend, algo, head, tightening, logger) fails inside ``compose``. Value ranges (a cost limit
outside (0, 1), a negative learning rate, ...) are checked by :func:`validate`, which every entry point
calls right after composing, before any work starts; each message names the offending key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from quasinav.agent.algorithms import ALGORITHMS
from quasinav.agent.distributions import TAIL_DFS
from quasinav.agent.env_factory import BACKENDS
from quasinav.agent.networks import DEFAULT_PURSUIT_SPEED, DEFAULT_TURN_GAIN
from quasinav.planning.route_field import ROUTE_MODES
from quasinav.quasimetrics import HEADS
from quasinav.safe import TIGHTENERS
from quasinav.terrain import SCENARIO_NAMES
from quasinav.transforms.quasimetric_state import QM_INPUTS

__all__ = ["TrainConfig", "EvalConfig", "EvalRunConfig", "option", "validate", "register_configs"]


def _choices(name: str, names) -> type[Enum]:
    """An Enum of the registry's ``names``: the config choices, so a typo fails inside ``compose``."""
    return Enum(name, {n: n for n in names})


# every choice below is derived from its registry: adding a scenario, backend, algorithm or head there (plus its
# conf/ file) is all it takes
ScenarioName = _choices("ScenarioName", SCENARIO_NAMES)
Backend = _choices("Backend", BACKENDS)
AlgoName = _choices("AlgoName", ALGORITHMS)
HeadName = _choices("HeadName", HEADS)
TighteningKind = _choices("TighteningKind", TIGHTENERS)


RouteMode = _choices("RouteMode", ("none", *ROUTE_MODES))
QuasimetricInputsKind = _choices("QuasimetricInputsKind", QM_INPUTS)


class QuasimetricTarget(Enum):
    energy = "energy"
    cost = "cost"


class EmbeddingLoss(Enum):
    cost = "cost"
    contrastive = "contrastive"
    segment = "segment"


class QuasimetricFrame(Enum):
    world = "world"
    local = "local"


class LoggerBackend(Enum):
    wandb = "wandb"
    csv = "csv"
    none = "none"


def _positive(key: str, value) -> None:
    if not value > 0:
        raise ValueError(f"{key} must be > 0, got {value}")


def _non_negative(key: str, value) -> None:
    if not value >= 0:
        raise ValueError(f"{key} must be >= 0, got {value}")


def _open_unit(key: str, value) -> None:
    if not 0 < value < 1:
        raise ValueError(f"{key} must lie in (0, 1), got {value}")


@dataclass
class ScenarioConfig:
    """Which scenario, which training maps (seeds) and generator overrides (see ScenarioParams)."""

    name: ScenarioName = ScenarioName.hill
    train_maps: int = 8  # training terrains: seeds 0..train_maps-1
    eval_map_offset: int = 1000  # held-out terrains: seeds eval_map_offset + k
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        _positive("scenario.train_maps", self.train_maps)
        _non_negative("scenario.eval_map_offset", self.eval_map_offset)
        if self.eval_map_offset < self.train_maps:
            raise ValueError(f"scenario.eval_map_offset ({self.eval_map_offset}) overlaps the training maps "
                             f"(0..{self.train_maps - 1})")


@dataclass
class EnvConfig:
    """Simulator backend and physics settings."""

    backend: Backend = Backend.twin
    num_envs: int = 8
    max_steps: int = 600  # 60 s at 10 Hz
    physics_hz: int = 120
    control_hz: int = 10
    device: str = "cpu"
    # the goal terms added to the paper's reward (quasinav.envs.settings.EnvSettings)
    goal_bonus: float = 50.0
    progress_weight: float = 1.0
    failure_penalty: float = 10.0

    def __post_init__(self):
        _positive("env.num_envs", self.num_envs)
        for key in ("goal_bonus", "progress_weight", "failure_penalty"):
            _non_negative(f"env.{key}", getattr(self, key))
        _positive("env.max_steps", self.max_steps)
        _positive("env.control_hz", self.control_hz)
        if self.physics_hz % self.control_hz:
            raise ValueError(f"env.physics_hz ({self.physics_hz}) must be a multiple of env.control_hz ({self.control_hz})")


@dataclass
class TighteningConfig:
    """Adaptive constraint tightening d_k = delta - m_k (quasinav.safe tighteners)."""

    kind: TighteningKind = TighteningKind.pi
    alpha: float = 0.05  # UCB level: margin term t_{n-1, 1-alpha} * s / sqrt(n)
    eta: float = 0.5  # integral gain (rate units per update)
    m_max: Optional[float] = None  # margin cap, < algo.cost_limit; None: half the cost limit
    margin: float = 0.01  # the "fixed" variant's constant margin, < algo.cost_limit

    def __post_init__(self):
        _open_unit("tightening.alpha", self.alpha)
        _non_negative("tightening.eta", self.eta)
        if self.m_max is not None:
            _non_negative("tightening.m_max", self.m_max)
        _non_negative("tightening.margin", self.margin)


@dataclass
class QuasimetricConfig:
    """The quasimetric head d(s, g) trained online on the traversal cost."""

    head: HeadName = HeadName.iqe
    loss: EmbeddingLoss = EmbeddingLoss.cost
    # what qm_state holds (quasinav.transforms.quasimetric_state): world position only, or position and the
    # terrain read from the map there (soil, roughness, slope, normal, grain), so d prices the ground on any map
    inputs: QuasimetricInputsKind = QuasimetricInputsKind.position
    # the step cost d learns: the measured ``energy`` (J; asymmetric, and > 0 on flat ground, so routes
    # differ in length) or the scenario ``cost`` (the hill's C_hill is 0 on flat ground)
    target: QuasimetricTarget = QuasimetricTarget.energy
    # where pairs are compared (quasinav.transforms.quasimetric_state.local_frame): as they are (``world``), or
    # with positions relative to the first state (``local``: an edge's weight depends on the move and the terrain,
    # not on where on the map it lies; needs loss=segment, which fits driven segments of <= max_segment steps)
    frame: QuasimetricFrame = QuasimetricFrame.world
    max_segment: int = 16
    cost_scale: float = 0.01  # quasimetric units per target unit (0.01: d in hundreds of J)
    dim: int = 64
    components: int = 8  # IQE components (dim must be divisible)
    hidden: int = 128
    lr: float = 1e-3
    lagrange_lr: float = 1e-2  # the cost loss's dual ascent
    updates_per_iter: int = 20
    batch_size: int = 256
    buffer_size: int = 50_000  # transitions kept for the online quasimetric loss
    offset: float = 30.0  # cost-loss softplus offset, above most cost-to-go values (cost units)
    epsilon: float = 0.05  # cost-loss tolerance of d(s, s') <= c
    margin: float = 1.0  # contrastive-loss hinge margin

    def __post_init__(self):
        for key in ("dim", "components", "hidden", "updates_per_iter", "batch_size", "buffer_size", "offset",
                    "epsilon", "margin", "cost_scale", "max_segment"):
            _positive(f"quasimetric.{key}", getattr(self, key))
        _positive("quasimetric.lr", self.lr)
        _positive("quasimetric.lagrange_lr", self.lagrange_lr)
        if self.dim % self.components:
            raise ValueError(f"quasimetric.dim ({self.dim}) must be divisible by quasimetric.components ({self.components})")
        if option(self.frame) == "local" and option(self.loss) != "segment":
            raise ValueError(f"quasimetric.frame=local compares no random pairs: it needs quasimetric.loss=segment, "
                             f"got quasimetric.loss={option(self.loss)}")


@dataclass
class AlgoConfig:
    """The algorithm (quasinav.agent.algorithms): CPO-family (quasinav, cpo), first-order (ppo_lag, ppo, qrl),
    Monte-Carlo (htron_style), off-policy (terp_style) or fixed (ganav_style, pursuit, random); and the
    quasimetric uses."""

    name: AlgoName = AlgoName.quasinav
    gamma: float = 0.99
    gae_lambda: float = 0.95
    cost_limit: float = 0.02  # delta_v: allowed per-step violation rate (the paper reports ~2% with tightening)
    target_kl: float = 0.01
    fvp_subsample: int = 5  # CPO's Fisher-vector products on every k-th sample of the batch (1: all; CPOStep)
    hidden: int = 128
    critic_lr: float = 1e-3
    critic_epochs: int = 10
    minibatch_size: int = 512
    actor_lr: float = 3e-4  # first-order methods
    ppo_epochs: int = 10
    clip_epsilon: float = 0.2
    lagrangian_lr: float = 0.05
    use_embedding: bool = True  # quasimetric embedding features for actor and critics
    quasimetric_baseline: bool = True  # V(s, g) = -d(s, g) + learned residual
    shaping: bool = True  # reward + shaping_weight * (d(s, g) - d(s', g)) (quasinav.agent.networks)
    shaping_weight: float = 1.0
    # Proposition 1 in the loop (quasinav.planning.route_field): plan on the map graph with the learned d as
    # edge costs ("learned"), the true energy ("oracle", a privileged reference) or the edge length
    # ("distance", the control: the safe graph without a cost model); the policy then
    # sees the route's look-ahead point and d(s, g) becomes the route's cost-to-go
    route: RouteMode = RouteMode.none
    # residual actor on a pure-pursuit prior towards the route point (or the goal without a route)
    pursuit_prior: bool = True
    pursuit_turn_gain: float = DEFAULT_TURN_GAIN  # the prior's turn rate (rad/s) per rad of bearing to the point
    pursuit_speed: float = DEFAULT_PURSUIT_SPEED  # m/s the prior drives at (the oracle's nominal speed)
    route_stride: int = 2  # map samples per graph node
    route_lookahead: float = 2.0  # m along the route to the steering point
    route_interpolate: bool = False  # steer to the blend of the 4 nearest nodes' points (continuous), not the nearest's
    # string-pulling: the steering point moves on along the route (up to 4 x route_lookahead m) while every route node
    # it passes lies within this many metres of the straight line to it; 0: off
    route_straighten: float = 0.0
    route_margin_deg: float = 0.0  # the route keeps this far inside the slope / pitch / roll limits (ablation=safe_margin: 5)
    # htron_style (quasinav.agent.algorithms.htron_style): heavy-tailed REINFORCE
    student_t_df: float = 1.0  # the policy's Student-t degrees of freedom: 1 (Cauchy) or 2 (closed-form tails)
    reinforce_steps: int = 1  # Adam steps per iteration on the whole batch's REINFORCE loss
    reinforce_max_grad_norm: float = 1.0  # each step's gradient-norm clip
    # off-policy learners (terp_style: DDPG on a replay buffer to which every iteration's episodes are appended)
    replay_size: int = 50_000  # transitions kept; all of them go into each checkpoint (bit-exact resume)
    utd_ratio: float = 0.02  # gradient steps per new transition, each on minibatch_size replayed transitions
    target_tau: float = 0.005  # Polyak rate of the target actor and critic
    exploration_std: float = 0.3  # fixed pre-tanh std of the Tanh-Normal's exploration noise (DDPG's action noise)
    # terp_style's reward (quasinav.agent.algorithms.terp_style.terp_reward): TERP's relative weights times this
    terp_reward_scale: float = 0.01
    terp_patch_spacing: float = 0.25  # m between elevation_patch samples (the env's: the map resolution)

    def __post_init__(self):
        _open_unit("algo.gamma", self.gamma)
        if not 0 <= self.gae_lambda <= 1:
            raise ValueError(f"algo.gae_lambda must lie in [0, 1], got {self.gae_lambda}")
        _open_unit("algo.cost_limit", self.cost_limit)
        for key in ("target_kl", "fvp_subsample", "critic_lr", "actor_lr", "clip_epsilon", "lagrangian_lr", "hidden",
                    "critic_epochs", "ppo_epochs", "minibatch_size", "route_stride", "route_lookahead",
                    "shaping_weight", "pursuit_turn_gain", "pursuit_speed"):
            _positive(f"algo.{key}", getattr(self, key))
        _non_negative("algo.route_margin_deg", self.route_margin_deg)
        _non_negative("algo.route_straighten", self.route_straighten)
        for key, default in (("pursuit_turn_gain", DEFAULT_TURN_GAIN), ("pursuit_speed", DEFAULT_PURSUIT_SPEED)):
            if not self.pursuit_prior and getattr(self, key) != default:
                raise ValueError(f"algo.{key}={getattr(self, key)} sets the pursuit prior, but algo.pursuit_prior="
                                 f"false: set algo.pursuit_prior=true or leave algo.{key} at its default {default}")
        for key, off in (("route_interpolate", False), ("route_straighten", 0.0)):
            if self.route == RouteMode.none and getattr(self, key) != off:
                value, unset = (str(v).lower() for v in (getattr(self, key), off))  # as the overrides spell them
                raise ValueError(f"algo.{key}={value} moves the route's steering points, but algo.route=none plans no "
                                 f"route: set algo.route or leave algo.{key}={unset}")
        if self.student_t_df not in TAIL_DFS:
            raise ValueError(f"algo.student_t_df must be one of {TAIL_DFS} (a closed-form tail mass), "
                             f"got {self.student_t_df}")
        _positive("algo.reinforce_steps", self.reinforce_steps)
        _positive("algo.reinforce_max_grad_norm", self.reinforce_max_grad_norm)
        for key in ("replay_size", "utd_ratio", "exploration_std", "terp_reward_scale", "terp_patch_spacing"):
            _positive(f"algo.{key}", getattr(self, key))
        if not 0 < self.target_tau <= 1:
            raise ValueError(f"algo.target_tau must lie in (0, 1], got {self.target_tau}")


@dataclass
class LoggerConfig:
    """wandb (offline unless WANDB_MODE says otherwise), csv, or none; metrics.csv is written always."""

    backend: LoggerBackend = LoggerBackend.csv
    mode: str = "offline"
    project: str = "quasinav"
    group: Optional[str] = None
    tags: list[str] = field(default_factory=list)

    def __post_init__(self):
        if self.mode not in ("online", "offline", "disabled", "dryrun"):
            raise ValueError(f"logger.mode must be online, offline, disabled or dryrun, got {self.mode!r}")


@dataclass
class EvalConfig:
    """Held-out evaluation: fixed seeded terrains and start/goal pairs, deterministic policy."""

    backend: Backend = Backend.pybullet
    episodes: int = 10
    seed: int = 12345
    max_steps: int = 600
    every: int = 0  # evaluate every N iterations during training (0: only at the end)
    # episodes run in this many forked processes at once (null: the cores this process may use; 1: in-process)
    workers: Optional[int] = None
    episode_timeout_s: float = 600.0  # wall clock an episode may take in a worker before it is stopped and failed
    reverse: bool = False  # drive each held-out pair goal -> start (B -> A), the other half of the asymmetry check

    def __post_init__(self):
        _positive("eval.episodes", self.episodes)
        _positive("eval.max_steps", self.max_steps)
        _non_negative("eval.every", self.every)
        if self.workers is not None and not self.workers >= 1:
            raise ValueError(f"eval.workers must be an integer >= 1 or null (the machine's cores), got {self.workers}")
        _positive("eval.episode_timeout_s", self.episode_timeout_s)


@dataclass
class TrainConfig:
    """Primary config of ``quasinav-train``."""

    seed: int = 0
    threads: int = 1  # torch intra-op threads (more thrash on shared cores; raise on a big machine)
    iterations: int = 50
    checkpoint_every: int = 5
    resume: Optional[str] = None  # a run directory to continue
    experiment: str = "default"
    ablation: str = "full"
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    tightening: TighteningConfig = field(default_factory=TighteningConfig)
    quasimetric: QuasimetricConfig = field(default_factory=QuasimetricConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self):
        _non_negative("seed", self.seed)
        _positive("threads", self.threads)
        limit = self.algo.cost_limit
        if self.tightening.m_max is not None and not self.tightening.m_max < limit:
            raise ValueError(f"tightening.m_max ({self.tightening.m_max}) must be < algo.cost_limit ({limit})")
        if not self.tightening.margin < limit:
            raise ValueError(f"tightening.margin ({self.tightening.margin}) must be < algo.cost_limit ({limit})")
        _positive("iterations", self.iterations)
        _positive("checkpoint_every", self.checkpoint_every)
        if self.ablation == "no_tightening" and self.tightening.kind.name != "none":
            raise ValueError(f"ablation=no_tightening is tightening=none; it cannot be combined with "
                             f"tightening={self.tightening.kind.name}")


@dataclass
class EvalRunConfig:
    """Primary config of ``quasinav-eval``: a trained run directory and the evaluation settings."""

    run_dir: str = "???"
    eval: EvalConfig = field(default_factory=EvalConfig)


def option(value) -> str:
    """The name of a config choice, whether an enum member (typed config) or a plain string."""
    return value.name if isinstance(value, Enum) else str(value)


def validate(cfg: DictConfig):
    """Build the typed config object (runs every range check); raises ValueError naming the bad key."""
    return OmegaConf.to_object(cfg)


def register_configs() -> None:
    """Register the schemas so ``conf/train.yaml`` and ``conf/eval.yaml`` can name them in their defaults."""
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalRunConfig)
