"""Atomic checkpoints with clear errors on corrupt or mismatched files.

A checkpoint is one ``torch.save`` dict with a ``"meta"`` entry (format version, the configuration it was
written under and its fingerprint, iteration), so a mismatch can name the keys that differ. Writing goes to
a temporary file in the same directory, is flushed to disk, then renamed over the target, so a crash
mid-write never leaves a truncated checkpoint behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import torch

from quasinav.config.compose import flatten

__all__ = ["CheckpointError", "latest_checkpoint", "save_checkpoint", "load_checkpoint", "config_fingerprint",
           "config_differences", "FORMAT_VERSION"]

FORMAT_VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: corrupt, truncated, another format, or another configuration."""


def config_fingerprint(config: dict) -> str:
    """A stable hash of the parts of a config that must match to resume (JSON-serialisable dict)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]


def latest_checkpoint(run_dir) -> Path:
    """Where a training run keeps its checkpoint: ``<run_dir>/checkpoints/latest.pt``."""
    return Path(run_dir) / "checkpoints" / "latest.pt"


def save_checkpoint(path, state: dict, *, config: dict, iteration: int) -> Path:
    """Write ``state`` plus metadata (``config``: the settings a resumption must match) to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(format=FORMAT_VERSION, fingerprint=config_fingerprint(config), config=config, iteration=iteration)
    payload = dict(state, meta=meta)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def config_differences(saved: dict | None, current: dict, most: int = 8) -> str:
    """The keys whose values differ, as ``key (checkpoint a, this run b)``.

    >>> config_differences({"algo": {"hidden": 128}, "seed": 0}, {"algo": {"hidden": 64}, "seed": 0, "new": 1})
    'algo.hidden (checkpoint 128, this run 64), new (checkpoint unset, this run 1)'
    """
    if saved is None:
        return "the checkpoint does not record its configuration, so which keys differ is unknown"
    a, b = flatten(saved), flatten(current)
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k, "unset") != b.get(k, "unset"))
    text = ", ".join(f"{k} (checkpoint {a.get(k, 'unset')}, this run {b.get(k, 'unset')})" for k in keys[:most])
    return text + (f" and {len(keys) - most} more" if len(keys) > most else "")


def load_checkpoint(path, *, config: dict | None = None) -> dict:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Raises FileNotFoundError for a missing file and :class:`CheckpointError` for a corrupt file, another
    format version, or (when ``config`` is given) a checkpoint written under another configuration, naming
    the keys that differ.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # torch raises several types for truncated / garbage files
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({type(err).__name__}: {err})") from err
    meta = payload.get("meta") if isinstance(payload, dict) else None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path} is not a QuasiNav checkpoint of format {FORMAT_VERSION}")
    if config is not None and meta["fingerprint"] != config_fingerprint(config):
        raise CheckpointError(f"checkpoint {path} was written under another configuration: "
                              f"{config_differences(meta.get('config'), config)}; resume with the run's own config")
    return payload
