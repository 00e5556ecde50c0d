"""The research workflow as a user runs it: sweep, resume, re-evaluate, aggregate, and what failures leave."""

import csv
import json

import pytest
import torch
from omegaconf import OmegaConf

from quasinav.cli import preflight
from quasinav.cli.demo import main as demo_main
from quasinav.config.compose import compose_config, compose_job_config
from quasinav.training.provenance import cpu_model, git_revision
from quasinav.training.run_logger import read_metrics

SMOKE = ["experiment=smoke", "iterations=1", "eval.episodes=1"]


def _strict_json(text: str):
    def reject(constant):
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=reject)


def _save_run_config(run_dir, overrides):
    run_dir.mkdir(parents=True)
    cfg = compose_config("train", overrides)
    OmegaConf.save(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), run_dir / "config.yaml")


@pytest.mark.slow
def test_sweep_of_two_tightening_variants_reevaluation_and_aggregate(tmp_path, run_cli):
    sweep = tmp_path / "sweep"
    run_cli(["quasinav.cli.train", "-m", *SMOKE, "tightening=none,ucb", "seed=0,1", f"hydra.sweep.dir={sweep}"],
            tmp_path)
    runs = sorted(p.parent for p in sweep.glob("*/config.yaml"))
    assert [r.name.split("_", 1)[1] for r in runs] == [
        f"hill_eval.episodes-1+experiment-smoke+iterations-1+tightening-{kind}_seed{seed}"
        for kind in ("none", "ucb") for seed in (0, 1)]
    # re-evaluate one run: it starts from the run's own eval settings (twin, 20 steps), episodes overridden
    proc = run_cli(["quasinav.cli.eval", f"run_dir={runs[0]}", "eval.episodes=3"], tmp_path)
    written = proc.stdout.strip().splitlines()[-1].removeprefix("wrote ")
    assert written.startswith(f"{runs[0]}/eval/") and written.endswith("/eval.json")
    record = _strict_json(open(written).read())
    assert record["backend"] == "twin" and record["episodes"] == 3
    assert max(ep["steps"] for ep in record["per_episode"]) <= 20
    assert _strict_json(proc.stdout[proc.stdout.index("{"):proc.stdout.rindex("}") + 1]) == record["metrics"]

    run_cli(["quasinav.cli.aggregate", "--in", str(sweep), "--out", str(tmp_path / "results")], tmp_path)
    table = (tmp_path / "results" / "table_ablations.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| quasinav")]
    assert len(rows) == 2
    assert rows[0].startswith("| quasinav (tightening.kind=none) | 1 × twin, 3 × twin | ") and "(n=2)" in rows[0]
    assert rows[1].startswith("| quasinav (tightening.kind=ucb) | 1 × twin | ") and "(n=2)" in rows[1]
    assert "seeds [0, 1]" in table
    jsons = list(tmp_path.rglob("*.json"))
    assert len([p for p in jsons if p.name == "eval.json"]) == 5  # four runs' and the re-evaluation's
    for path in jsons:
        _strict_json(path.read_text())
    # archived (no checkpoints), the record tabulates the same
    archive = tmp_path / "archive"
    run_cli(["quasinav.cli.aggregate", "--in", str(sweep), "--archive", str(archive), "--out",
             str(tmp_path / "from_archive"), "--command", "x"], tmp_path)
    assert len(list(archive.glob("*/config.yaml"))) == 4 and not list(archive.rglob("*.pt"))
    assert len(list(archive.rglob("eval.json"))) == 5
    again = (tmp_path / "from_archive" / "table_ablations.md").read_text()
    assert [line for line in again.splitlines() if line.startswith("| quasinav")] == rows
    # one row per run, with what produced it: the code's revision and the run's wall time
    assert len(list(archive.rglob("provenance.json"))) == 4
    with open(tmp_path / "from_archive" / "runs.csv") as f:
        table = list(csv.DictReader(f))
    assert [(r["tightening"], r["seed"]) for r in table] == [("none", "0"), ("none", "1"), ("ucb", "0"), ("ucb", "1")]
    assert {r["git_sha"] for r in table} == {git_revision()}
    assert {r["cpu"] for r in table} == {f"{cpu_model()} ({torch.backends.cpu.get_cpu_capability()})"}
    assert all(float(r["wall_s"]) > 0 and r["scenario"] == "hill" and r["algo"] == "quasinav" for r in table)
    assert table[0]["episodes"] == "3" and float(table[0]["success_rate"]) >= 0  # the latest evaluation's metrics
    assert (tmp_path / "from_archive" / "success_vs_violation.png").stat().st_size > 0
    methods = (tmp_path / "from_archive" / "table_methods.md").read_text()
    assert "| Success (%) | paper's QuasiNav (reported) | 93.2 |" in methods  # the paper's hill number beside ours


@pytest.mark.slow
def test_resume_with_only_iterations_continues_a_run_started_with_overrides(tmp_path, run_cli):
    run = tmp_path / "run"
    run_cli(["quasinav.cli.train", *SMOKE, "tightening=ucb", f"hydra.run.dir={run}"], tmp_path)
    proc = run_cli(["quasinav.cli.train", f"resume={run}", "algo.hidden=64", "seed=2"], tmp_path, ok=False)
    assert "so algo.hidden, seed cannot be overridden" in proc.stderr
    proc = run_cli(["quasinav.cli.train", f"resume={run}", "iterations=2"], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no new run directory
    per_m = _strict_json((run / "eval.json").read_text())["metrics"]["energy_per_progress_m"]
    summary = "n/a (no progress)" if per_m is None else f"{per_m:.1f}"
    assert f", {summary} J per m of progress to the goal," in proc.stdout + proc.stderr
    assert torch.load(run / "checkpoints" / "latest.pt", weights_only=False)["meta"]["iteration"] == 2
    assert [step for step, _ in read_metrics(run / "metrics.csv")["train/iteration"]][-1] > 0
    assert len(read_metrics(run / "metrics.csv")["train/iteration"]) == 2
    config = OmegaConf.load(run / "config.yaml")
    assert (config.tightening.kind, config.env.num_envs, config.iterations) == ("ucb", 2, 2)
    assert OmegaConf.load(run / ".hydra" / "overrides.yaml")[-1] == "tightening=ucb"  # the start's, kept


@pytest.mark.slow
def test_failed_cli_calls_leave_nothing_behind(tmp_path, run_cli):
    calls = {
        "bad value": (["quasinav.cli.train", "env.num_envs=0"], "env.num_envs must be > 0, got 0"),
        "unknown key": (["quasinav.cli.train", "+algo.hiddn=3"], "Key 'hiddn' not in 'AlgoConfig'"),
        "bad resume": (["quasinav.cli.train", f"resume={tmp_path / 'nowhere'}"], "a quasinav-train run directory?"),
        "bad job of a sweep": (["quasinav.cli.train", "-m", "algo.cost_limit=0.05,1.5"],
                               "algo.cost_limit must lie in (0, 1), got 1.5"),
        "grid without -m": (["quasinav.cli.train", "sweep=ablations"], "start it with -m"),
        "nonexistent run_dir": (["quasinav.cli.eval", "run_dir=/nonexistent/run"], "a quasinav-train run directory?"),
        "no run_dir": (["quasinav.cli.eval"], "run_dir is missing"),
    }
    for name, (args, message) in calls.items():
        stderr = run_cli(args, tmp_path, ok=False).stderr
        assert message in stderr and "nothing was written" in stderr and "Traceback" not in stderr, (name, stderr)
        assert list(tmp_path.iterdir()) == [], name
    assert not (tmp_path / "nonexistent").exists()


def test_eval_starts_from_the_runs_own_eval_settings(tmp_path):
    _save_run_config(tmp_path / "run", ["experiment=smoke", "tightening=ucb"])
    cfg = compose_job_config("eval", [f"run_dir={tmp_path / 'run'}", "eval.episodes=5"])
    assert (cfg.eval.episodes, cfg.eval.max_steps, cfg.eval.backend.value) == (5, 20, "twin")
    assert cfg.tightening.kind.value == "ucb" and cfg.env.num_envs == 2


def test_resume_takes_the_runs_config_and_only_resume_insensitive_overrides(tmp_path):
    _save_run_config(tmp_path / "run", ["experiment=smoke", "tightening=ucb"])
    cfg = compose_job_config("train", [f"resume={tmp_path / 'run'}", "iterations=9", "eval.episodes=4"])
    assert (cfg.iterations, cfg.eval.episodes, cfg.eval.max_steps) == (9, 4, 20)
    assert (cfg.tightening.kind.value, cfg.env.num_envs, cfg.resume) == ("ucb", 2, str(tmp_path / "run"))
    with pytest.raises(ValueError, match="so env.num_envs, experiment cannot be overridden"):
        compose_job_config("train", [f"resume={tmp_path / 'run'}", "experiment=smoke", "env.num_envs=4"])


def test_help_lists_groups_launchers_and_examples(tmp_path, run_cli):
    train = run_cli(["quasinav.cli.train", "--help"], tmp_path).stdout
    for line in ("tightening: fixed, integral, none, pi, ucb", "sweep: ablations, tightening", "slurm (submitit",
                 'pip install "quasinav[cluster]"', "quasinav-train -m sweep=ablations"):
        assert line in train
    assert "ray" not in train and train.count("\n  quasinav-train ") == 3
    evaluate = run_cli(["quasinav.cli.eval", "--help"], tmp_path).stdout
    assert evaluate.count("\n  quasinav-eval ") == 3
    for key in ("run_dir", "eval.backend", "eval.episodes", "eval.max_steps", "eval.seed"):
        assert f"\n  {key} " in evaluate
    assert not any(f"{group}:" in evaluate for group in ("algo", "ablation", "scenario", "sweep", "tightening"))
    assert list(tmp_path.iterdir()) == []


def test_launcher_without_its_plugin_names_the_pip_install(monkeypatch):
    monkeypatch.setattr(preflight.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(SystemExit, match=r'hydra/launcher=slurm needs .*: pip install "quasinav\[cluster\]"'):
        preflight.require_launcher_plugin("quasinav-train", ["-m", "hydra/launcher=slurm"])


def test_demo_help_has_the_whole_description_and_defaults(capsys):
    with pytest.raises(SystemExit):
        demo_main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "then a held-out evaluation in PyBullet of the learned policy and of a uniformly random policy" in text
    assert "(default: results/demo)" in text
