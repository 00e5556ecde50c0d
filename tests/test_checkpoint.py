"""Atomic checkpoints and their error messages."""

import os

import pytest
import torch

from quasinav.training.checkpoint import CheckpointError, config_fingerprint, load_checkpoint, save_checkpoint

CONFIG = {"algo": {"hidden": 128, "name": "cpo"}, "seed": 0}


def test_round_trip_keeps_tensors_and_meta(tmp_path):
    state = {"w": torch.arange(5.0), "rng": torch.get_rng_state(), "nested": {"k": 3}}
    path = save_checkpoint(tmp_path / "c.pt", state, config=CONFIG, iteration=7)
    got = load_checkpoint(path, config=CONFIG)
    assert torch.equal(got["w"], state["w"]) and torch.equal(got["rng"], state["rng"])
    assert got["nested"] == {"k": 3} and got["meta"]["iteration"] == 7
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]  # no temp file left behind


def test_failed_write_leaves_previous_checkpoint_intact(tmp_path, monkeypatch):
    path = save_checkpoint(tmp_path / "c.pt", {"v": 1}, config=CONFIG, iteration=1)

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(path, {"v": 2}, config=CONFIG, iteration=2)
    monkeypatch.undo()
    assert load_checkpoint(path)["v"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.pt"]


def test_corrupt_truncated_foreign_and_mismatched_checkpoints_raise(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"v": torch.zeros(100)}, config=CONFIG, iteration=1)
    other = {"algo": {"hidden": 64, "name": "cpo"}, "seed": 0, "new_key": True}
    with pytest.raises(CheckpointError, match=r"another configuration: algo\.hidden \(checkpoint 128, this run 64\), "
                                              r"new_key \(checkpoint unset, this run True\);"):
        load_checkpoint(path, config=other)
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


def test_a_checkpoint_without_its_configuration_says_so(tmp_path):
    torch.save({"meta": {"format": 1, "fingerprint": "0" * 16, "iteration": 1}}, tmp_path / "old.pt")
    with pytest.raises(CheckpointError, match="does not record its configuration"):
        load_checkpoint(tmp_path / "old.pt", config=CONFIG)
