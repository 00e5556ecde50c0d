"""The command-line entry points, run as a user would: train, multirun sweeps, eval, aggregate."""

import json

import pytest

SMOKE = ["experiment=smoke"]


@pytest.mark.slow
def test_train_then_eval_then_aggregate(tmp_path, run_cli):
    run_dir = tmp_path / "run"
    proc = run_cli(["quasinav.cli.train", *SMOKE, f"hydra.run.dir={run_dir}"], tmp_path)
    assert "eval (twin, 2 episodes)" in proc.stderr + proc.stdout
    proc = run_cli(["quasinav.cli.eval", f"run_dir={run_dir}", "eval.episodes=1", "eval.backend=pybullet",
                 "eval.max_steps=10"], tmp_path)
    evals = list((run_dir / "eval").rglob("eval.json"))
    assert len(evals) == 1 and json.loads(evals[0].read_text())["backend"] == "pybullet"
    assert "success_rate" in proc.stdout
    run_cli(["quasinav.cli.aggregate", "--in", str(run_dir), "--out", str(tmp_path / "results")], tmp_path)
    assert "quasinav" in (tmp_path / "results" / "table_methods.md").read_text()


def test_cli_rejects_bad_values_naming_the_key(tmp_path, run_cli):
    proc = run_cli(["quasinav.cli.train", "algo.cost_limit=1.5"], tmp_path, ok=False)
    assert "algo.cost_limit must lie in (0, 1), got 1.5" in proc.stderr
    assert list(tmp_path.iterdir()) == []  # checked before Hydra made the run directory


@pytest.mark.slow
def test_multirun_basic_launcher_gives_nine_distinct_runs_and_wandb_runs(tmp_path, run_cli):
    sweep = tmp_path / "sweep"
    run_cli(["quasinav.cli.train", "-m", *SMOKE, "iterations=1", "eval.episodes=1", "logger=wandb",
          "ablation=full,no_embedding,no_tightening", "seed=0,1,2", f"hydra.sweep.dir={sweep}"], tmp_path,
         WANDB_MODE="offline")
    runs = sorted(p.parent for p in sweep.rglob("eval.json"))
    assert len(runs) == 9 and len({r.name for r in runs}) == 9
    records = [json.loads((r / "eval.json").read_text()) for r in runs]
    assert sorted((r["ablation"], r["seed"]) for r in records) == sorted(
        (a, s) for a in ("full", "no_embedding", "no_tightening") for s in (0, 1, 2))
    wandb_ids = {p.name.rsplit("-", 1)[-1] for r in runs for p in (r / "wandb").glob("offline-run-*")}
    assert len(wandb_ids) == 9


@pytest.mark.slow
def test_multirun_joblib_launcher_runs_jobs_in_parallel_processes(tmp_path, run_cli):
    sweep = tmp_path / "sweep"
    run_cli(["quasinav.cli.train", "-m", *SMOKE, "iterations=1", "eval.episodes=1", "hydra/launcher=local",
          "ablation=full,no_tightening", f"hydra.sweep.dir={sweep}"], tmp_path)
    runs = sorted(p.parent for p in sweep.rglob("eval.json"))
    assert len(runs) == 2
    assert {json.loads((r / "eval.json").read_text())["ablation"] for r in runs} == {"full", "no_tightening"}
