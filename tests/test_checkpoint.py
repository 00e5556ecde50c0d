"""Atomic checkpoints and their error messages."""

import os

import pytest
import torch

from quasinav.training.checkpoint import CheckpointError, config_fingerprint, load_checkpoint, save_checkpoint


def test_round_trip_keeps_tensors_and_meta(tmp_path):
    state = {"w": torch.arange(5.0), "rng": torch.get_rng_state(), "nested": {"k": 3}}
    path = save_checkpoint(tmp_path / "c.pt", state, fingerprint="abc", iteration=7)
    got = load_checkpoint(path, fingerprint="abc")
    assert torch.equal(got["w"], state["w"]) and torch.equal(got["rng"], state["rng"])
    assert got["nested"] == {"k": 3} and got["meta"]["iteration"] == 7
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]  # no temp file left behind


def test_failed_write_leaves_previous_checkpoint_intact(tmp_path, monkeypatch):
    path = save_checkpoint(tmp_path / "c.pt", {"v": 1}, fingerprint="f", iteration=1)

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(path, {"v": 2}, fingerprint="f", iteration=2)
    monkeypatch.undo()
    assert load_checkpoint(path)["v"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.pt"]


def test_corrupt_truncated_foreign_and_mismatched_checkpoints_raise(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"v": torch.zeros(100)}, fingerprint="f1", iteration=1)
    with pytest.raises(CheckpointError, match="another configuration"):
        load_checkpoint(path, fingerprint="f2")
    data = path.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(tmp_path / "trunc.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"weights": 1}, tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="not a QuasiNav checkpoint"):
        load_checkpoint(tmp_path / "foreign.pt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")


def test_fingerprint_is_order_independent_and_sensitive():
    assert config_fingerprint({"a": 1, "b": 2}) == config_fingerprint({"b": 2, "a": 1})
    assert config_fingerprint({"a": 1}) != config_fingerprint({"a": 2})
