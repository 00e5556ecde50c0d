"""Hydra configs: every combination composes; the schema rejects typos and bad values by key."""

import itertools

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException

from quasinav.config.compose import compose_config
from quasinav.config.schema import option

SCENARIOS = ("undulating", "hill", "directional")
ALGOS = ("quasinav", "cpo", "ppo_lag", "ppo")
ABLATIONS = ("full", "no_embedding", "no_tightening", "route_distance", "route_oracle", "no_route", "safe_margin")


@pytest.mark.parametrize("scenario, algo, ablation", list(itertools.product(SCENARIOS, ALGOS, ABLATIONS)))
def test_every_combination_composes(scenario, algo, ablation):
    cfg = compose_config("train", [f"scenario={scenario}", f"algo={algo}", f"ablation={ablation}"])
    assert cfg.scenario.name.value == scenario and cfg.algo.name.value == algo and cfg.ablation == ablation


@pytest.mark.parametrize("group, field, options", [("tightening", "kind", ["none", "ucb", "integral", "pi", "fixed"]),
                                                   ("quasimetric", "head", ["asym_norm", "iqe", "sum", "mrn"]),
                                                   ("logger", "backend", ["csv", "none", "wandb"]),
                                                   ("env", "backend", ["twin", "pybullet"])])
def test_group_options_select_what_they_name(group, field, options):
    for choice in options:
        assert option(compose_config("train", [f"{group}={choice}"])[group][field]) == choice


@pytest.mark.parametrize(
    "override, error, message",
    [
        ("scenario=mars", MissingConfigException, "scenario/mars"),
        ("algo.cost_limt=0.1", ConfigCompositionException, "algo.cost_limt"),
        ("env.backend=gazebo", ConfigCompositionException, "env.backend"),
        ("algo.cost_limit=-0.1", ValueError, "algo.cost_limit must lie in \\(0, 1\\), got -0.1"),
        ("algo.cost_limit=1.5", ValueError, "algo.cost_limit"),
        ("algo.gamma=1.0", ValueError, "algo.gamma"),
        ("quasimetric.dim=30", ValueError, "quasimetric.dim \\(30\\) must be divisible"),
        ("env.physics_hz=125", ValueError, "env.physics_hz"),
        ("iterations=0", ValueError, "iterations must be > 0"),
        ("logger.mode=sometimes", ValueError, "logger.mode"),
        ("scenario.eval_map_offset=3", ValueError, "scenario.eval_map_offset"),
        ("algo.route=dijkstra", ConfigCompositionException, "algo.route"),
        ("algo.route_lookahead=0", ValueError, "algo.route_lookahead must be > 0"),
        ("algo.route_margin_deg=-1", ValueError, "algo.route_margin_deg"),
        ("algo.pursuit_turn_gain=0", ValueError, "algo.pursuit_turn_gain must be > 0"),
        ("quasimetric.target=time", ConfigCompositionException, "quasimetric.target"),
        ("env.goal_bonus=-5", ValueError, "env.goal_bonus must be >= 0"),
        ("algo.fvp_subsample=0", ValueError, "algo.fvp_subsample must be > 0"),
        ("algo.fvp_subsample=2.5", ConfigCompositionException, "fvp_subsample"),
        # a misspelt preset must not run the defaults instead
        ("experiment=dmeo", MissingConfigException, "experiment/dmeo"),
        ("sweep=ablation", MissingConfigException, "sweep/ablation"),
    ],
)
def test_bad_configs_fail_naming_the_key(override, error, message):
    with pytest.raises(error, match=message):
        compose_config("train", [override])


def test_blending_the_steering_points_of_no_route_is_refused():
    with pytest.raises(ValueError, match="algo.route_interpolate=true .* algo.route=none"):
        compose_config("train", ["algo.route=none", "algo.route_interpolate=true"])


@pytest.mark.parametrize("override, message", [
    (["algo.route=oracle", "algo.route_straighten=-0.1"], "algo.route_straighten must be >= 0"),
    (["algo.route=none", "algo.route_straighten=0.25"], "algo.route_straighten=0.25 .* algo.route=none"),
    (["algo=terp_style", "algo.pursuit_turn_gain=1.0"], "algo.pursuit_turn_gain=1.0 .* algo.pursuit_prior=false"),
    (["algo=terp_style", "algo.pursuit_speed=1.0"], "algo.pursuit_speed=1.0 .* algo.pursuit_prior=false"),
    (["algo.pursuit_speed=0"], "algo.pursuit_speed must be > 0"),
])
def test_follower_settings_that_would_do_nothing_are_refused(override, message):
    with pytest.raises(ValueError, match=message):
        compose_config("train", override)


def test_typo_in_an_ablation_file_fails(tmp_path):
    """A user-supplied ablation with a misspelt key must not compose silently."""
    from hydra import compose, initialize_config_dir

    from quasinav.config.paths import config_dir
    from quasinav.config.schema import register_configs

    (tmp_path / "ablation").mkdir()
    (tmp_path / "ablation" / "typo.yaml").write_text("# @package _global_\nalgo:\n  use_embeding: false\n")
    register_configs()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        with pytest.raises(ConfigCompositionException, match="use_embeding"):
            compose("train", overrides=["ablation=typo", f"hydra.searchpath=[file://{tmp_path}]"])


def test_wandb_logger_defaults_offline_and_groups(monkeypatch):
    monkeypatch.delenv("WANDB_MODE", raising=False)
    cfg = compose_config("train", ["logger=wandb", "ablation=no_tightening", "scenario=directional"])
    assert cfg.logger.mode == "offline"
    assert cfg.logger.group == "default/directional/no_tightening"
    assert list(cfg.logger.tags) == ["directional", "quasinav", "no_tightening"]
    monkeypatch.setenv("WANDB_MODE", "disabled")
    assert compose_config("train", ["logger=wandb"]).logger.mode == "disabled"


def test_experiment_presets_compose():
    for exp in ("table1", "table2", "smoke", "demo", "ablation_small", "binding", "baselines"):
        cfg = compose_config("train", [f"experiment={exp}"])
        assert cfg.experiment == exp


@pytest.mark.parametrize("overrides, margin, ablation", [
    ([], 0.0, "full"),  # the defaults: only the hard limits in the route graph
    (["ablation=safe_margin"], 5.0, "safe_margin"),
    (["experiment=binding"], 0.0, "full"),
    (["experiment=binding", "ablation=safe_margin"], 5.0, "safe_margin"),  # an experiment must not mask the ablation
    (["experiment=demo"], 5.0, "safe_margin"),  # the main job keeps the hand-set margin, and says so
    (["experiment=demo", "ablation=full"], 0.0, "full"),
])
def test_route_margin_comes_from_the_ablation_not_the_experiment(overrides, margin, ablation):
    cfg = compose_config("train", overrides)
    assert cfg.algo.route_margin_deg == margin and cfg.ablation == ablation and cfg.algo.cost_limit == 0.02
