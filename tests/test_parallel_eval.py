"""Parallel, crash-safe held-out evaluation: worker processes give the serial results, a killed or hanging
worker loses only its episode, and reruns reuse only the episodes of the same policy and settings."""

import os
import re
import signal
import time

import pytest
import torch

from quasinav.cli.demo import evaluate_random, random_policy_for, start_random_episodes
from quasinav.config.compose import compose_config
from quasinav.evaluation.episode_files import episode_path
from quasinav.evaluation.held_out import EvaluationError, evaluate_policy, held_out_episodes
from quasinav.evaluation.records import dumps, read_json
from quasinav.evaluation.worker_pool import BackgroundJob

TWIN = ["eval.backend=twin", "eval.episodes=3", "eval.max_steps=25"]


def _cfg(*overrides):
    return compose_config("train", [*TWIN, *overrides])


class Calls:
    """A ``policy_for`` wrapper that logs (pid, map seed) of every call to a file, from any process."""

    def __init__(self, path, policy_for=random_policy_for):
        self.path, self.policy_for = path, policy_for

    def __call__(self, scenario):
        with open(self.path, "a") as f:
            f.write(f"{os.getpid()} {scenario.seed}\n")
        return self.policy_for(scenario)

    def read(self) -> list[tuple[int, int]]:
        if not self.path.exists():
            return []
        return [tuple(int(v) for v in line.split()) for line in self.path.read_text().splitlines()]


def _trajectories(out_dir, episodes: int):
    return [read_json(episode_path(out_dir, k))["positions"] for k in range(episodes)]


@pytest.mark.parametrize("backend, episodes", [("twin", 3), ("pybullet", 2)])
def test_two_workers_give_the_serial_episodes_of_the_random_policy(backend, episodes, tmp_path):
    settings = [f"eval.backend={backend}", f"eval.episodes={episodes}", "eval.max_steps=15"]
    calls = Calls(tmp_path / "calls.txt")
    serial = evaluate_policy(_cfg(*settings, "eval.workers=1"), calls, tmp_path / "serial", policy_id="random")
    parallel = evaluate_policy(_cfg(*settings, "eval.workers=2"), calls, tmp_path / "parallel", policy_id="random")
    assert (serial["workers"], parallel["workers"]) == (1, 2)
    pids = [pid for pid, _ in calls.read()]
    assert pids[:episodes] == [os.getpid()] * episodes and os.getpid() not in pids[episodes:]
    assert len(set(pids[episodes:])) == episodes  # one forked process per episode
    assert dumps(parallel["per_episode"]) == dumps(serial["per_episode"])  # NaN-safe exact comparison
    assert dumps(parallel["metrics"]) == dumps(serial["metrics"])
    assert _trajectories(tmp_path / "parallel", episodes) == _trajectories(tmp_path / "serial", episodes)
    # the random policy really is random across episodes, and moved the robot
    paths = _trajectories(tmp_path / "serial", episodes)
    assert len({str(p[1:]) for p in paths}) == episodes and all(p[0] != p[-1] for p in paths)


def test_episodes_are_seeded_per_episode_whatever_the_callers_rng(tmp_path):
    torch.manual_seed(0)
    a = evaluate_policy(_cfg("eval.workers=1"), random_policy_for, tmp_path / "a")
    state = torch.get_rng_state()
    torch.manual_seed(1)
    b = evaluate_policy(_cfg("eval.workers=1"), random_policy_for, tmp_path / "b")
    assert dumps(a["per_episode"]) == dumps(b["per_episode"])
    torch.manual_seed(0)
    evaluate_policy(_cfg("eval.workers=1", "eval.episodes=1"), random_policy_for, tmp_path / "c")
    assert torch.equal(torch.get_rng_state(), state)  # the caller's RNG stream is left where it was


def _killed_on(map_seed):
    def policy_for(scenario):
        if scenario.seed == map_seed:
            os.kill(os.getpid(), signal.SIGKILL)
        return random_policy_for(scenario)

    return policy_for


def test_a_killed_worker_loses_only_its_episode_and_a_rerun_runs_only_that_one(tmp_path):
    cfg = _cfg("eval.workers=2")
    scenarios = held_out_episodes(cfg)
    with pytest.raises(EvaluationError, match=rf"1 of 3 .*\n  episode 1 \(map seed {scenarios[1].seed}\): killed by "
                                              "SIGKILL") as err:
        evaluate_policy(cfg, _killed_on(scenarios[1].seed), tmp_path / "run", policy_id="random")
    assert err.value.failures == {1: "killed by SIGKILL"}
    assert [episode_path(tmp_path / "run", k).exists() for k in range(3)] == [True, False, True]
    assert not (tmp_path / "run" / "eval.json").exists()

    calls = Calls(tmp_path / "calls.txt")
    resumed = evaluate_policy(cfg, calls, tmp_path / "run", policy_id="random")
    assert [seed for _, seed in calls.read()] == [scenarios[1].seed]
    assert resumed["episodes_run"] == 1 and resumed["episodes"] == 3
    whole = evaluate_policy(_cfg("eval.workers=1"), random_policy_for, tmp_path / "whole")
    assert dumps(resumed["per_episode"]) == dumps(whole["per_episode"])


def test_a_hanging_episode_times_out_and_the_others_finish(tmp_path):
    cfg = _cfg("eval.workers=2", "eval.episode_timeout_s=3")
    hang_seed = held_out_episodes(cfg)[0].seed

    def policy_for(scenario):
        if scenario.seed == hang_seed:
            time.sleep(120)
        return random_policy_for(scenario)

    start = time.perf_counter()
    with pytest.raises(EvaluationError, match=r"episode 0 \(map seed \d+\): timed out after 3 s"):
        evaluate_policy(cfg, policy_for, tmp_path, policy_id="random")
    assert time.perf_counter() - start < 60
    assert [episode_path(tmp_path, k).exists() for k in range(3)] == [False, True, True]


@pytest.mark.parametrize("workers", [1, 2])
def test_an_exception_in_an_episode_is_reported_with_its_message(workers, tmp_path):
    cfg = _cfg(f"eval.workers={workers}")
    bad_seed = held_out_episodes(cfg)[2].seed

    def policy_for(scenario):
        if scenario.seed == bad_seed:
            raise ValueError(f"no policy for map {scenario.seed}")
        return random_policy_for(scenario)

    with pytest.raises(EvaluationError, match=rf"episode 2 \(map seed {bad_seed}\): ValueError: no policy for map"):
        evaluate_policy(cfg, policy_for, tmp_path, policy_id="random")
    assert [episode_path(tmp_path, k).exists() for k in range(3)] == [True, True, False]


def test_a_failed_evaluation_leaves_no_earlier_eval_json_behind(tmp_path):
    cfg = _cfg("eval.episodes=1", "eval.workers=1")
    evaluate_policy(cfg, random_policy_for, tmp_path)
    assert (tmp_path / "eval.json").exists()

    def broken(scenario):
        raise RuntimeError("broken policy")

    with pytest.raises(EvaluationError, match="RuntimeError: broken policy"):
        evaluate_policy(cfg, broken, tmp_path)
    assert not (tmp_path / "eval.json").exists()


def test_recorded_episodes_are_reused_only_for_the_same_policy_and_settings(tmp_path):
    def runs(policy_id, *overrides):
        return evaluate_policy(_cfg("eval.episodes=2", *overrides), random_policy_for, tmp_path,
                               policy_id=policy_id)["episodes_run"]

    assert runs("a") == 2
    assert runs("a", "eval.workers=1", "eval.episode_timeout_s=100") == 0  # how it runs does not matter
    assert runs("a", "eval.episodes=3") == 1  # more episodes: only the new one runs
    assert runs("b") == 2  # another policy
    assert runs("b", "eval.max_steps=20") == 2  # other eval settings
    assert runs("b", "eval.max_steps=20", "env.goal_bonus=10") == 2  # other env settings
    assert runs("b", "eval.max_steps=20", "env.goal_bonus=10", "eval.seed=7") == 2  # other start/goal pairs
    assert runs(None) == 2 and runs(None) == 2  # an unidentified policy's episodes are never reused


def test_forked_workers_are_not_used_once_cuda_is_initialised(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_initialized", lambda: True)
    calls = Calls(tmp_path / "calls.txt")
    record = evaluate_policy(_cfg("eval.workers=2"), calls, tmp_path)
    assert record["workers"] == 1 and [pid for pid, _ in calls.read()] == [os.getpid()] * 3


@pytest.mark.parametrize("override, message", [
    ("eval.workers=0", "eval.workers must be an integer >= 1 or null (the machine's cores), got 0"),
    ("eval.episode_timeout_s=-1", "eval.episode_timeout_s must be > 0, got -1"),
])
def test_eval_execution_settings_are_validated_naming_the_key(override, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        compose_config("train", [override])


@pytest.mark.parametrize("cores, workers", [(2, 2), (8, 3)])
def test_workers_default_to_the_available_cores_but_never_more_than_the_episodes(cores, workers, tmp_path,
                                                                                 monkeypatch):
    monkeypatch.setattr("quasinav.evaluation.held_out.available_cores", lambda: cores)
    cfg = _cfg()
    assert cfg.eval.workers is None
    calls = Calls(tmp_path / "calls.txt")
    assert evaluate_policy(cfg, calls, tmp_path)["workers"] == workers
    assert os.getpid() not in [pid for pid, _ in calls.read()]


def test_a_background_job_reports_how_its_process_ended():
    assert BackgroundJob(lambda job: None, "fine").wait() is None
    assert BackgroundJob(lambda job: os._exit(3), "dies").wait() == "exit code 3"
    assert BackgroundJob(lambda job: os.kill(os.getpid(), signal.SIGKILL), "killed").wait() == "killed by SIGKILL"


def test_the_main_job_runs_the_random_episodes_a_failed_background_evaluation_left(tmp_path, caplog):
    cfg = _cfg("eval.workers=1")
    half_done = BackgroundJob(lambda job: os._exit(1), "evaluation that dies first")
    record = evaluate_random(cfg, tmp_path / "random", half_done)
    assert record["episodes_run"] == 3 and "exit code 1" in caplog.text
    assert evaluate_random(cfg, tmp_path / "random", None)["episodes_run"] == 0  # a rerun reuses them


def test_the_main_job_records_the_random_episodes_beside_the_training(tmp_path, monkeypatch):
    monkeypatch.setattr("quasinav.cli.demo.available_cores", lambda: 2)
    cfg = _cfg("threads=1", "eval.workers=2")
    started = start_random_episodes(cfg, tmp_path / "random")
    assert started is not None and started.wait() is None
    assert evaluate_random(cfg, tmp_path / "random", started)["episodes_run"] == 0  # all recorded by the job
    evaluate_policy(_cfg("eval.workers=1"), random_policy_for, tmp_path / "serial", policy_id="random")
    assert _trajectories(tmp_path / "random", 3) == _trajectories(tmp_path / "serial", 3)
    monkeypatch.setattr("quasinav.cli.demo.available_cores", lambda: 1)
    assert start_random_episodes(cfg, tmp_path / "none") is None  # no core to spare: after the training
