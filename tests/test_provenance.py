"""Run provenance (quasinav.training.provenance): the revision, the wall time, kept across a resume."""

import json
import subprocess
import time

import pytest

from quasinav.training.provenance import PROVENANCE, cpu_model, git_revision, run_provenance


def test_a_resumed_run_adds_its_wall_time_and_keeps_its_start(tmp_path):
    with run_provenance(tmp_path):
        time.sleep(0.05)
    first = json.loads((tmp_path / PROVENANCE).read_text())
    assert first["wall_s"] >= 0.05 and first["finished"] is not None
    with run_provenance(tmp_path):
        time.sleep(0.05)
    second = json.loads((tmp_path / PROVENANCE).read_text())
    assert second["started"] == first["started"] and second["wall_s"] >= first["wall_s"] + 0.05


def test_the_cpu_kind_is_recorded_because_float_results_depend_on_it(tmp_path):
    with run_provenance(tmp_path):
        pass
    record = json.loads((tmp_path / PROVENANCE).read_text())
    assert record["cpu"] == cpu_model() and record["cpu"].strip() != ""
    assert record["cpu_capability"] in ("DEFAULT", "AVX2", "AVX512", "ZVECTOR", "VSX", "SVE256")


def test_a_run_that_fails_still_records_its_wall_time(tmp_path):
    with pytest.raises(RuntimeError), run_provenance(tmp_path):
        raise RuntimeError("crash")
    assert json.loads((tmp_path / PROVENANCE).read_text())["finished"] is not None


def test_revision_names_the_commit_and_uncommitted_changes(tmp_path):
    assert git_revision(tmp_path) == "unknown"  # not a checkout
    git = lambda *args: subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)  # noqa: E731
    git("init", "-q")
    (tmp_path / "a.txt").write_text("1")
    git("add", "a.txt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "c")
    sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True).stdout.strip()
    assert git_revision(tmp_path) == sha
    (tmp_path / "a.txt").write_text("2")
    assert git_revision(tmp_path) == f"{sha}-dirty"
