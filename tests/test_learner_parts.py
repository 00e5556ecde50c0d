"""The learner made of parts: registries behind every config choice, and what each ablation switches in the
learner's code paths (not in the YAML)."""

from pathlib import Path

import pytest
import torch

from quasinav.agent import collect_episodes
from quasinav.agent.algorithms import ALGORITHMS
from quasinav.agent.env_factory import BACKENDS
from quasinav.agent.networks import ResidualQuasimetricValue
from quasinav.config.compose import compose_config
from quasinav.quasimetrics import HEADS
from quasinav.safe import TIGHTENERS, FixedTightening, NoTightening, PITightening
from quasinav.terrain import SCENARIO_NAMES
from quasinav.training.loop import build

CONF = Path(__file__).resolve().parents[1] / "conf"
SMOKE = ["experiment=smoke", "logger=none"]


@pytest.mark.parametrize("group, registry", [("algo", ALGORITHMS), ("quasimetric", HEADS), ("tightening", TIGHTENERS),
                                             ("scenario", SCENARIO_NAMES), ("env", BACKENDS)])
def test_every_registered_choice_has_its_config_file_and_nothing_else(group, registry):
    assert {p.stem for p in (CONF / group).glob("*.yaml")} == set(registry)


@pytest.mark.parametrize("group, registry", [("algo", ALGORITHMS), ("quasimetric", HEADS), ("tightening", TIGHTENERS)])
def test_every_registered_choice_composes_and_names_itself(group, registry):
    key = {"algo": "name", "quasimetric": "head", "tightening": "kind"}[group]
    for name in registry:
        cfg = compose_config("train", [f"{group}={name}", *(["tightening=none"] if name == "ppo" else [])])
        assert getattr(cfg[group], key).name == name


def _learner(*overrides):
    env, learner = build(compose_config("train", [*SMOKE, *overrides]))
    env.close()
    return learner


def test_full_method_plans_with_the_learned_quasimetric_and_tightens_the_limit():
    learner = _learner("ablation=full")
    assert learner.quasimetric is not None and learner.guidance.mode == "learned"
    assert learner.guidance.quasimetric is learner.quasimetric
    assert isinstance(learner.actor_update.tightener, PITightening)
    assert isinstance(learner.critic.module, ResidualQuasimetricValue)
    assert learner.actor_update.loss.tensor_keys.reward == "shaped_reward"
    assert "qm_embedding" in learner.prepare[-1].in_keys


def test_no_embedding_removes_every_use_of_the_quasimetric():
    learner = _learner("ablation=no_embedding")
    assert learner.quasimetric is None and learner.guidance is None and learner.quasimetric_update is None
    assert not isinstance(learner.critic.module, ResidualQuasimetricValue)
    assert learner.actor_update.loss.tensor_keys.reward == "reward"
    assert learner.prepare[-1].in_keys == ["observation"]


def test_no_tightening_keeps_the_method_and_drops_only_the_margin():
    learner = _learner("ablation=no_tightening")
    assert type(learner.actor_update.tightener) is NoTightening and learner.guidance.mode == "learned"
    with pytest.raises(ValueError, match="ablation=no_tightening is tightening=none"):
        compose_config("train", ["ablation=no_tightening", "tightening=ucb"])


@pytest.mark.parametrize("ablation, mode", [("route_distance", "distance"), ("route_oracle", "oracle")])
def test_route_controls_change_only_the_edge_weights(ablation, mode):
    learner = _learner(f"ablation={ablation}")
    assert learner.guidance.mode == mode and learner.quasimetric is not None


def test_baselines_default_to_the_raw_limit_and_ppo_refuses_a_tightener():
    assert type(_learner("algo=cpo").actor_update.tightener) is NoTightening
    assert type(_learner("algo=ppo_lag").actor_update.tightener) is NoTightening
    assert isinstance(_learner("algo=ppo_lag", "tightening=fixed").actor_update.tightener, FixedTightening)
    ppo = _learner("algo=ppo")
    assert ppo.cost_critic is None and not ALGORITHMS["ppo"].constrained
    with pytest.raises(ValueError, match="algo.name=ppo has no constraint"):
        _learner("algo=ppo", "tightening=pi")


@pytest.mark.parametrize("algo", ["ppo", "ppo_lag"])
def test_first_order_losses_compute_no_critic_loss_the_critic_update_would_discard(algo):
    env, learner = build(compose_config("train", [*SMOKE, f"algo={algo}"]))
    batch, mask = collect_episodes(env, learner.policy, 20, on_reset=learner.begin_episodes)
    env.close()
    learner._prepare(batch, mask)
    learner.actor_update.estimate_advantages(batch)
    losses = learner.actor_update.loss(batch[mask])
    assert "loss_objective" in losses.keys() and "loss_critic" not in losses.keys()
    assert "loss_cost_critic" not in losses.keys()


def test_learner_state_round_trips_and_rejects_a_foreign_state():
    learner = _learner("ablation=full")
    other = _learner("ablation=full", "seed=1")
    other.load_state_dict(learner.state_dict())
    for a, b in zip(learner.actor.parameters(), other.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    with pytest.raises(ValueError, match="learner state has keys"):
        _learner("ablation=no_embedding").load_state_dict(learner.state_dict())


def test_policy_fingerprint_follows_the_acting_parameters_only():
    torch.manual_seed(0)
    learner = _learner("ablation=full")
    before = learner.policy_fingerprint()
    torch.manual_seed(0)
    assert _learner("ablation=full").policy_fingerprint() == before  # same seed, same initialisation
    learner.critic_update.optim.param_groups[0]["params"][0].data.add_(1.0)  # the critic does not act
    assert learner.policy_fingerprint() == before
    next(learner.quasimetric.parameters()).data.add_(1e-3)  # the quasimetric plans the route
    assert learner.policy_fingerprint() != before


def test_segment_fit_in_the_loop_trains_on_segments_of_each_collected_episode():
    """quasimetric.loss=segment: each collected step gets a segment of its own episode (never into the masked
    tail), its energy the sum of the steps it spans, its end state the s' of its last step; the update trains."""
    cfg = compose_config("train", [*SMOKE, "quasimetric.inputs=terrain", "quasimetric.frame=local",
                                   "quasimetric.loss=segment", "quasimetric.max_segment=6"])
    env, learner = build(cfg)
    torch.manual_seed(0)
    batch, mask = collect_episodes(env, learner.policy, 30, on_reset=learner.begin_episodes)
    env.close()
    assert learner.quasimetric.frame == "local" and learner.quasimetric_update.needs_segments
    assert mask.all()  # no episode ends this soon: end env 0's at step 12, as a done there would
    mask = mask.clone()
    mask[0, 12:] = False
    learner._prepare(batch, mask)
    steps = batch["future", "qm_state"].new_zeros(mask.shape)
    energy = batch["next", "energy"].squeeze(-1)
    for n in range(mask.shape[0]):
        end = int(mask[n].sum())  # one episode per row: the real steps come first
        for t in range(end):
            match = [k for k in range(1, 7) if t + k <= end and torch.equal(batch["future", "qm_state"][n, t],
                                                                             batch["next", "qm_state"][n, t + k - 1])]
            assert match, (n, t)
            k = match[0]
            steps[n, t] = k
            assert float(batch["future", "energy"][n, t]) == pytest.approx(float(energy[n, t:t + k].sum()), rel=1e-5)
    assert steps[mask].max() > 1  # segments longer than one step
    metrics = learner.update(batch, mask)
    assert metrics["quasimetric/loss_segment"] > 0


def test_a_local_frame_quasimetric_needs_the_segment_loss():
    with pytest.raises(ValueError, match="quasimetric.frame=local .* needs quasimetric.loss=segment, got "
                                         "quasimetric.loss=cost"):
        compose_config("train", [*SMOKE, "quasimetric.loss=cost"])  # QuasiNav's frame is local
