"""Smoke test of the main job (quasinav-demo) with tiny budgets."""

import json

from quasinav.cli.demo import main

TINY = ["iterations=1", "env.num_envs=2", "env.max_steps=20", "eval.episodes=1", "eval.max_steps=15",
        "quasimetric.updates_per_iter=1", "scenario=undulating"]


def test_main_job_trains_evaluates_both_policies_and_prints_the_table(tmp_path, capsys):
    overrides = [a for o in TINY for a in ("--override", o)]
    main(["--out", str(tmp_path), "--report", str(tmp_path / "main_job.md"), *overrides])
    out = capsys.readouterr().out
    assert "QuasiNav" in out and "random" in out and "energy per straight-line metre" in out
    assert "\nundulating scenario, 1 held-out episodes in pybullet" in out
    report = (tmp_path / "main_job.md").read_text()
    assert "quasinav-demo --out" in report and "cores" in report and "energy per metre of progress" in report
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == {"learned", "random", "frames"} and summary["frames"] > 0
    for run in ("run", "random"):
        record = json.loads((tmp_path / run / "eval.json").read_text())
        assert record["backend"] == "pybullet" and record["episodes"] == 1
    # both policies faced the same held-out episode
    learned = json.loads((tmp_path / "run" / "eval.json").read_text())["per_episode"][0]
    random = json.loads((tmp_path / "random" / "eval.json").read_text())["per_episode"][0]
    assert learned["oracle_energy_J"] == random["oracle_energy_J"]
